mission: remap a port the leaf lacks
blackboard:
  robot_pose: {type: pose}
tree:
  ToyReadPose:
    remap: {pos: robot_pose}

# expect: 5:3 undeclared-key
# expect: 6:13 unknown-port
