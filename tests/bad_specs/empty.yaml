# expect: {file}: the spec is empty
# schema: rejects
