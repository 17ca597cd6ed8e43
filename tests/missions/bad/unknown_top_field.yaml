mission: extra
paramz:
  speed: {type: float, default: 0.2}
tree: succeed

# expect: 2:1 unknown-field
