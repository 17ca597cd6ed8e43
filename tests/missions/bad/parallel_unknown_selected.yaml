mission: parallel selects a child that does not exist
tree:
  parallel:
    policy: selected
    selected: [drive]
    children:
      - wait: {name: drive_to_goal, seconds: 1}
      - wait: {name: watch, seconds: 2}

# expect: 5:15 unknown-child
