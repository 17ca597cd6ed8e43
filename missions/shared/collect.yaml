# The first and second implementations' block collection (arm, gripper) and shelter construction
# (hopper), shared by the primary and fallback missions. Missions pull them in with
# `include: [shared/collect.yaml]`; this file includes what every mission shares (common.yaml).
description: Block collection with the arm and shelter construction with the hopper.

include: [common.yaml]

blackboard:
  column_counts: {type: list, default: [0, 0], carry: true}
  flipper: {type: str, default: A, carry: true}
  last_release_s: {type: float, default: -100.0, carry: true}
  flipper_switched_s: {type: float, default: -100.0, carry: true, description: the release the flipper last switched for}

subtrees:
  block collection:
    description: >-
      The document's Block Collection: (a far block: first drive with the planner to face it from
      a short way off), align with the block in view, creep up until the gripper's switch closes,
      grasp, drop it into the hopper (`hopper flipper`, beside the tasks, switches the flipper).
    tree:
      sequence:
        name: block collection
        children:
          - subtree: get near the block
          - MoveArm: {pose: ready, gripper: open}
          - timeout:
              seconds: 25
              child: ApproachBlock
          - GraspBlock
          # logged as soon as the block is in: the sixth hands over to construction during the stow
          - log: "{blocks_stored} block(s) stored, columns {column_counts}"
          - MoveArm: {pose: stow}

  hopper flipper:
    description: >-
      The hopper's servo code, run beside the tasks: a set delay after each release, switch the
      flipper to the other column, while the robot drives on to the next block.
    tree:
      repeat:
        name: hopper flipper
        child: {SwitchFlipper: {delay: 2.0}}

  fetch a block seen before:
    description: >-
      Drive with the planner to face a block seen earlier but not collected (past another the
      robot went for, or while the hopper was full), so that block collection sees it and takes
      over. Fails when the memory holds none worth the trip, or on a bump.
    tree:
      sequence:
        name: fetch a block seen before
        children:
          - ChooseRememberedBlock
          - timeout:
              seconds: 30
              child:
                sequence:
                  name: drive to face it
                  memory: false  # the bump check first, every tick
                  children:
                    - inverter: {child: DetectCollision}
                    - sequence:
                        children:
                          - PlanPath: {planner: rrt, avoid_blocks: true}
                          - FollowPath: {max_speed: 0.4}
                          - TurnToGoal

  shelter construction:
    description: >-
      The document's Shelter Construction: plan to the construction site, navigate there, release
      the tower by opening the hopper and driving forward.
    tree:
      sequence:
        name: shelter construction
        children:
          - MoveArm: {pose: stow}
          - recovery:
              retries: 4
              child:
                sequence:
                  name: go to the site
                  children:
                    - ChooseSite  # again on each attempt: the blocks seen on the way count
                    - sequence:
                        name: drive to the stop
                        memory: false
                        children:
                          - inverter: {child: DetectCollision}
                          - selector:  # the blocks on the way go in the memory the planner routes round
                              children: [DetectBlocks, succeed]
                          - StopClearOfBlocks  # a block seen under the stop: choose it again
                          - sequence:
                              children:
                                - PlanPath: {planner: rrt, avoid_blocks: true}
                                - FollowPath: {max_speed: 0.4}
                                - TurnToGoal
              recover:
                selector:
                  children:
                    - sequence:  # after a bump: back up, turn, re-localize
                        children:
                          - condition: collision
                          - subtree: collision state
                    - RecoverFromCollision: {back_up: 0.0}  # blocked, or no plan: turn only (a re-spread cloud maps nothing)
          - condition: not lost  # never release where a doubted pose puts the site (a kidnapped robot did, 1.4 m off)
          - DeployTower: {distance: 0.35}
          - log: "tower {towers_built} released"

  release here:
    description: Release the tower where the robot stands (when the site cannot be found).
    tree:
      sequence:
        name: release here
        children:
          - MoveArm: {pose: stow}
          - DeployTower: {distance: 0.35}
          - log: "tower {towers_built} released where the robot stood"
