mission: every problem is reported
round: {duration_s: -5}
blackboard:
  count: {type: int}
tree:
  sequence:
    memory: maybe
    children:
      - wiat: 1
      - condition: count > limit
      - set: {count: 1.5}

# expect: 2:21 bad-value
# expect: 7:13 bad-value
# expect: 9:9 unknown-node
# expect: 10:28 bad-expression
# expect: 11:22 key-type
