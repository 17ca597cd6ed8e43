# Collect the block in view: the document's block collection states as a tree.
mission: collect one
description: Align with the block in view, creep up until the gripper's switch closes, grasp it, drop it into the hopper and switch the flipper.
robot: rss2015
round: {duration_s: 60, deploy_before_end_s: 0}

blackboard:
  block_visible: {type: bool}
  block_colour: {type: str}
  block_bearing: {type: float}
  block_distance: {type: float}
  blocks_in_view: {type: int}
  blocks_stored: {type: int, default: 0, carry: true}
  column_counts: {type: list, default: [0, 0], carry: true}
  flipper: {type: str, default: A, carry: true}
  last_release_s: {type: float, default: -100.0}
  flipper_switched_s: {type: float, default: -100.0}

tree:
  sequence:
    name: block collection
    children:
      - DetectBlocks
      - log: "a {block_colour} block {block_distance} m away"
      - MoveArm: {pose: ready, gripper: open}
      - timeout:
          seconds: 25
          child:
            ApproachBlock
      - GraspBlock
      - log: "{blocks_stored} block(s) stored, columns {column_counts}"
      - MoveArm: {pose: stow}
      - SwitchFlipper: {delay: 2.0}
