mission: an arm leaf on a robot without an arm
robot: drive_over
tree:
  sequence:
    children:
      - ToyGrasp: {force: 1}

# expect: 6:9 capability
