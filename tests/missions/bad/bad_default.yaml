mission: default of the wrong type
blackboard:
  blocks_stored: {type: int, default: many}
tree: succeed

# expect: 3:39 bad-default
