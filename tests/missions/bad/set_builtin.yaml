mission: write a built-in key
tree:
  set: {tick: 3}

# expect: 3:9 read-only-key
