mission: no tree
description: the tree section is missing

# expect: 1:1 missing-field
