mission: unknown robot
robot: rss2051
tree: succeed

# expect: 2:8 unknown-robot
