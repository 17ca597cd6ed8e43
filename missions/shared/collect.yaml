# Shared subtrees of the first and second implementations: block collection, shelter
# construction and the collision state. Missions pull them in with `include: [shared/collect.yaml]`.
description: Block collection, shelter construction and the collision state, shared by the missions.

blackboard:
  pose: {type: pose, description: the filter's estimate}
  block_visible: {type: bool}
  block_colour: {type: str}
  block_bearing: {type: float}
  block_distance: {type: float}
  blocks_in_view: {type: int}
  blocks_stored: {type: int, default: 0, carry: true, description: blocks in the hopper}
  column_counts: {type: list, default: [0, 0], carry: true}
  flipper: {type: str, default: A, carry: true}
  last_release_s: {type: float, default: -100.0}
  towers_built: {type: int, default: 0, carry: true}
  goal: {type: pose}
  path: {type: path}
  planner: {type: str}
  plan_failures: {type: int, default: 0}
  strayed: {type: bool}
  blocked: {type: bool}
  collision: {type: bool}

subtrees:
  block collection:
    description: >-
      The document's Block Collection: (a far block: first drive with the planner to face it from
      a short way off), align with the block in view, creep up until the gripper's switch closes,
      grasp, drop it into the hopper, switch the flipper after a delay.
    tree:
      sequence:
        name: block collection
        children:
          - selector:
              name: get near it
              children:
                - condition: block_distance < 0.8  # near: servo straight in from here
                - sequence:
                    name: drive to face it
                    children:
                      - ChooseBlockApproach
                      - PlanPath: {planner: rrt, avoid_blocks: true}
                      - FollowPath: {max_speed: 0.3}
                      - TurnToGoal
                      - DetectBlocks
          - MoveArm: {pose: ready, gripper: open}
          - timeout:
              seconds: 25
              child: ApproachBlock
          - GraspBlock
          - MoveArm: {pose: stow}
          - SwitchFlipper: {delay: 2.0}
          - log: "{blocks_stored} block(s) stored, columns {column_counts}"

  shelter construction:
    description: >-
      The document's Shelter Construction: plan to the construction site, navigate there, release
      the tower by opening the hopper and driving forward.
    tree:
      sequence:
        name: shelter construction
        children:
          - MoveArm: {pose: stow}
          - ChooseSite
          - retry:
              attempts: 4
              child:
                selector:
                  memory: true
                  children:
                    - sequence:
                        name: go to the site
                        memory: false
                        children:
                          - inverter: {child: DetectCollision}
                          - sequence:
                              children:
                                - PlanPath: {planner: rrt, avoid_blocks: true}
                                - FollowPath: {max_speed: 0.25}
                                - TurnToGoal
                    - sequence:
                        children:
                          - subtree: collision state
                          - fail
          - DeployTower: {distance: 0.35}
          - log: "tower {towers_built} released"

  collision state:
    description: Back up, turn to a random heading, and spread the filter round its estimate.
    tree:
      sequence:
        name: collision state
        children:
          - RecoverFromCollision
          - ResetLocalization: {around_estimate: true, spread: 0.2}
