# What every mission shares, whatever the mechanism: the keys of the blocks in view and of the
# robot's tasks, getting near a block seen far off, and the collision state.
description: Keys, the approach to a far block and the collision state, shared by all missions.

blackboard:
  pose: {type: pose, description: the filter's estimate}
  block_visible: {type: bool}
  block_colour: {type: str}
  block_bearing: {type: float}
  block_distance: {type: float}
  blocks_in_view: {type: int}
  blocks_stored: {type: int, default: 0, carry: true, description: blocks held for the next construction}
  towers_built: {type: int, default: 0, carry: true}
  goal: {type: pose}
  path: {type: path}
  planner: {type: str}
  plan_failures: {type: int, default: 0}
  strayed: {type: bool}
  blocked: {type: bool}
  collision: {type: bool}

subtrees:
  get near the block:
    description: >-
      A block seen far off may lie past a wall corner, and a near one behind a wall's corner:
      drive with the planner to face it from a short way off, and look again. A near one with a
      clear way in is servoed to from where the robot is.
    tree:
      selector:
        name: get near the block
        children:
          - ClearWayToBlock: {within: 0.8}
          - timeout:
              seconds: 40
              child:
                sequence:
                  name: drive to face it
                  memory: false  # the bump check first, every tick; the drive resumes where it was
                  children:
                    - inverter: {child: DetectCollision}
                    - sequence:
                        children:
                          - ChooseBlockApproach
                          - PlanPath: {planner: rrt, avoid_blocks: true}
                          - FollowPath: {max_speed: 0.4}
                          - TurnToGoal
                          - DetectBlocks

  plan and follow:
    description: >-
      Plan to the goal (RRT round the loose blocks seen) and follow the path, checking for a bump
      every tick; fails on a bump, a failed plan, or a path it cannot follow.
    params:
      max_speed: {type: float, default: 0.4, min: 0.05, max: 0.5, unit: m/s, description: top forward speed}
    tree:
      sequence:
        name: plan and follow
        memory: false  # the bump check first, every tick; the drive resumes where it was
        children:
          - inverter: {child: DetectCollision}
          - sequence:
              children:
                - PlanPath: {planner: rrt, avoid_blocks: true}
                - FollowPath: {max_speed: "${args.max_speed}"}

  collision state:
    description: Back up, turn to a random heading, and spread the filter round its estimate.
    tree:
      sequence:
        name: collision state
        children:
          - RecoverFromCollision
          - ResetLocalization: {around_estimate: true, spread: 0.2}
