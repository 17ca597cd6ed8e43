mission: argument out of range
blackboard:
  count: {type: int}
tree:
  sequence:
    children:
      - ToyGrasp: {force: 25}
      - wait: -1

# expect: 7:27 bad-arg
# expect: 8:15 bad-arg
