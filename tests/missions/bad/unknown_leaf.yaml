mission: typo
tree:
  sequence:
    children:
      - wait: 1
      - ToyCont: {step: 2}

# expect: 6:9 unknown-node
