mission: a parameter default out of range
params:
  blocks_per_tower: {type: int, default: 9, min: 1, max: 6}
tree: succeed

# expect: 3:42 bad-param
