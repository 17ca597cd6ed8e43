mission: condition refers to an unknown parameter
tree:
  condition: params.speed > 1

# expect: 3:14 bad-expression
