# expect: {file}:3: the spec must be a mapping of sections, not a list
# schema: rejects
- actuator
- target
