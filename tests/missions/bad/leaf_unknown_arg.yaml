mission: unknown argument
tree:
  wait:
    seconds: 2
    secs: 2

# expect: 5:5 unknown-arg
