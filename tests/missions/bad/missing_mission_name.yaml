description: no mission name
tree:
  succeed

# expect: 1:1 missing-field
