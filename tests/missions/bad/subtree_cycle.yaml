mission: subtrees that use each other
subtrees:
  a:
    tree:
      sequence:
        children:
          - wait: 1
          - subtree: b
  b:
    tree:
      subtree: {use: a}
tree:
  subtree: a

# expect: 11:22 subtree-cycle
