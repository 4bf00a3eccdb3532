# expect: {file}:3: the spec must be a mapping of sections, not a str
# schema: rejects
paper-k3000
