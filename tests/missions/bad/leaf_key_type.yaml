mission: a leaf writes a key declared with another type
blackboard:
  count: {type: str}
tree:
  ToyCount: {step: 1}

# expect: 5:3 key-type
# expect: 5:3 key-type
