description: shared subtrees for the duplicate test
subtrees:
  collect:
    tree: {wait: 2}
