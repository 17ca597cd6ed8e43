mission: two kinds in one node
tree:
  sequence:
    children:
      - wait: 1
        name: pause

# expect: 5:9 bad-node
