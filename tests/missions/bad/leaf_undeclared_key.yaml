mission: a leaf reads an undeclared key
blackboard:
  robot_pose: {type: pose}
tree:
  sequence:
    children:
      - ToyReadPose

# expect: 7:9 undeclared-key
