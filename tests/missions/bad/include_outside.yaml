mission: include outside the folder
include:
  - ../good/../../../engine/x.yaml
tree: succeed

# expect: 3:5 include-outside
