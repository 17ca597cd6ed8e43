mission: empty sequence
tree:
  selector:
    children: []

# expect: 4:15 bad-value
