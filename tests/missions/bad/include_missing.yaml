mission: include a missing file
include: [shared/nothing_here.yaml]
tree: succeed

# expect: 2:11 include-missing
