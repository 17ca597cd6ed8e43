mission: set an undeclared key
blackboard:
  blocks_stored: {type: int}
tree:
  set: {blocks_stord: 1}

# expect: 5:9 undeclared-key
