mission: duplicate key
tree:
  wait:
    seconds: 1
    seconds: 2

# expect: 5:5 duplicate-key
