mission: unknown blackboard type
blackboard:
  count: {type: integer}
tree: succeed

# expect: 3:17 bad-value
