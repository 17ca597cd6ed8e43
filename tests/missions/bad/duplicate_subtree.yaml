mission: a subtree defined twice
include: [shared/collect.yaml]
subtrees:
  collect:
    tree: {wait: 1}
tree:
  subtree: collect

# expect: shared/collect.yaml:3:3 duplicate-name
