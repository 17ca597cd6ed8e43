mission: attribute access
blackboard:
  x: {type: str}
tree:
  guard:
    condition: "x.__class__ == 1"
    child: {wait: 1}

# expect: 6:17 bad-expression
