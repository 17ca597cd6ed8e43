mission: typo
tree:
  sequnce:
    children:
      - wait: 1

# expect: 3:3 unknown-node
