mission: undeclared key in a condition
blackboard:
  blocks_stored: {type: int}
tree:
  condition: "blocks_stored >= 6 and not lost"

# expect: 5:42 bad-expression
