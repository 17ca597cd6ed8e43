mission: ill-typed argument
tree:
  wait:
    seconds: soon

# expect: 4:14 bad-arg
