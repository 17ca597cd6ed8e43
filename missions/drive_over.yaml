# The alternate mechanical design on the drive-over robot profile: no arm and no hopper; the robot
# drives over a block so that it slides under the base into a walled channel, and at the site it
# lifts the channel's rear wall and drives on, leaving the blocks behind as a one-block-high wall.
# Exploration, localization, mapping and the collision state are the primary mission's.
mission: drive_over
description: Drive over blocks into the channel; lay them at the site as a one-block-high wall.
robot: drive_over
round: {duration_s: 600, deploy_before_end_s: 60}

params:
  blocks_per_wall: {type: int, default: 6, min: 1, max: 8, description: blocks that make the wall}
  rest_after_failure_s: {type: float, default: 12.0, min: 0, unit: s, description: "after a failed collection, how long to do something else"}

include: [shared/common.yaml]

blackboard:
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  mapped_walls: {type: int, default: 0}
  collect_after_s: {type: float, default: 0.0, description: "after a failed collection, explore until then"}

subtrees:
  drive-over collection:
    description: Get near the block in view, line up on it and drive over it until the channel takes it in.
    tree:
      sequence:
        name: drive-over collection
        children:
          - subtree: get near the block
          - timeout:
              seconds: 25
              child: DriveOverBlock
          - log: "{blocks_stored} block(s) in the channel"

  wall construction:
    description: Go to the site and leave the channel's blocks there as a wall, driving on with the rear wall up.
    tree:
      sequence:
        name: wall construction
        children:
          - ChooseSite: {drive_out: 0.5}
          - recovery:
              retries: 4
              child:
                sequence:
                  name: go to the site
                  memory: false
                  children:
                    - inverter: {child: DetectCollision}
                    - sequence:
                        children:
                          - PlanPath: {planner: rrt, avoid_blocks: true}
                          - FollowPath: {max_speed: 0.4}
                          - TurnToGoal
              recover:
                subtree: collision state
          - ReleaseChannel: {distance: 0.45}
          - set: {towers_built: {expr: towers_built + 1}}
          - log: "wall {towers_built} laid"

tree:
  parallel:
    name: drive over
    policy: selected
    selected: [tasks]
    children:
      - repeat:
          name: localization and mapping
          child:
            sequence:
              memory: false
              children:
                - Localize: {particles: 800}
                - selector:
                    children:
                      - guard: {condition: not lost, child: MapUnknownObstacles}  # never map from a wrong pose
                      - succeed
      - repeat:
          name: tasks
          child:
            selector:
              name: choose a task
              children:
                - sequence:
                    name: deploy time
                    children:
                      - condition: deploy_due and blocks_stored > 0 and towers_built == 0  # a wall stands: keep it
                      - subtree: wall construction
                - sequence:
                    name: wall laid
                    children:
                      - condition: towers_built > 0  # park: collecting on beside the wall drives into it
                      - Drive: {seconds: 2}  # stand still
                - sequence:
                    name: construct
                    children:
                      - condition: blocks_stored >= params.blocks_per_wall
                      - subtree: wall construction
                - sequence:
                    name: collect
                    children:
                      - condition: not deploy_due and round_elapsed_s >= collect_after_s
                      - DetectBlocks
                      - BlockAwayFromSite
                      - BlockNotGivenUp  # failed twice already (by a wall, in a corner): find another
                      - selector:
                          memory: true
                          children:
                            - subtree: drive-over collection
                            - sequence:
                                name: give this block a rest
                                children:
                                  - GiveUpBlock
                                  - set: {collect_after_s: {expr: round_elapsed_s + params.rest_after_failure_s}}
                                  - fail
                - sequence:
                    name: explore
                    children:
                      - ChooseExplorationGoal
                      - recovery:
                          retries: 3
                          child: {subtree: plan and follow}
                          recover:
                            selector:
                              children:
                                - sequence:
                                    children:
                                      - condition: collision
                                      - subtree: collision state
                                - RecoverFromCollision: {back_up: 0.0}
                - sequence:
                    name: nowhere to go
                    children:  # no goal or no plan from here: back off, turn, and choose again
                      - RecoverFromCollision: {back_up: 0.1}
                      - ResetLocalization: {around_estimate: true, spread: 0.1}
