mission: a call in a condition
blackboard:
  x: {type: int}
tree:
  condition: x > 1 and print(x)

# expect: 5:24 bad-expression
