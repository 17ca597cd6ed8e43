mission: substitute an unknown parameter
params:
  dwell_s: {type: float, default: 1.0}
tree:
  wait: "${params.dwel_s}"

# expect: 5:10 unknown-param
