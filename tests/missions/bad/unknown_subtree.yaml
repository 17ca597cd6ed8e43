mission: use of an unknown subtree
subtrees:
  collect_block:
    tree: succeed
tree:
  subtree: {use: collect_blocks}

# expect: 6:18 unknown-subtree
