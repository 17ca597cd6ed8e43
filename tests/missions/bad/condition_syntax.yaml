mission: syntax error in a condition
blackboard:
  x: {type: int}
tree:
  condition:
    expr: "x >= "

# expect: 6:16 bad-expression
