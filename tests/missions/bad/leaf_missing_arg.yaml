mission: missing argument
tree:
  sequence:
    children:
      - wait: {name: pause}

# expect: 5:9 missing-arg
