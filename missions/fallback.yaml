# The design document's second implementation: reflexive wall following (map-informed while the
# filter is healthy, purely reflexive otherwise), with the same block collection and shelter
# construction subtrees as the primary mission; while localized it also fetches the blocks it has
# seen and left (the block memory), between walls.
mission: fallback
description: Wall following with block collection on sight and construction at six blocks.
robot: rss2015
round: {duration_s: 600, deploy_before_end_s: 60}

params:
  blocks_per_tower: {type: int, default: 6, min: 1, max: 6, description: blocks that make a tower}
  rest_after_failure_s: {type: float, default: 12.0, min: 0, unit: s, description: "after a failed collection, how long that block is left alone"}
  release_lost_at_deploy_s: {type: float, default: 30.0, min: 0, unit: s, description: "at deploy time, lost this long: release where the robot stands"}
  release_lost_s: {type: float, default: 90.0, min: 0, unit: s, description: "with a full hopper, lost this long: release where the robot stands"}
  wall_timeout_s: {type: float, default: 40.0, min: 1, unit: s, description: "leave a wall after following it this long (one can circle an island for ever)"}

include: [shared/tasks.yaml]

blackboard:
  pose_cov: {type: list}
  lost: {type: bool, default: false}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  mapped_walls: {type: int, default: 0}
  collect_after_s: {type: float, default: 0.0, description: "after failed collections one on another, follow walls until then"}
  wall_state: {type: str}

tree:
  parallel:
    name: fallback
    policy: selected
    selected: [tasks]
    children:
      - sequence:
          name: localization and mapping
          children:
            - selector:
                children:
                  - condition: not lost
                  - ResetLocalization  # arrived here lost: start again from anywhere on the map
            - repeat:
                child:
                  sequence:
                    memory: false
                    children:
                      - Localize: {particles: 800}
                      - selector:  # the planner's trips to a block and to the site need the hidden walls
                          children:
                            - guard: {condition: not lost, child: MapUnknownObstacles}  # never from a wrong pose
                            - succeed
      - subtree: hopper flipper
      - repeat:
          name: tasks
          child:
            selector:
              name: choose a task
              children:
                - sequence:
                    name: deploy time
                    children:
                      - condition: deploy_due and blocks_stored > 0 and towers_built == 0
                      - selector:
                          children:
                            - sequence:
                                children:
                                  - condition: not lost
                                  - subtree: shelter construction
                            - sequence:  # lost for long: a tower anywhere beats none
                                children:
                                  - condition: localization_lost_s > params.release_lost_at_deploy_s
                                  - subtree: release here
                - subtree: keep the tower standing
                - sequence:
                    name: construct
                    children:
                      - condition: blocks_stored >= params.blocks_per_tower
                      - selector:
                          children:
                            - sequence:
                                children:
                                  - condition: not lost
                                  - subtree: shelter construction
                            - sequence:  # lost for long: a tower anywhere beats none
                                children:
                                  - condition: localization_lost_s > params.release_lost_s
                                  - subtree: release here
                - subtree: collect
                - subtree: fetch
                - selector:
                    name: wall following
                    children:
                      - sequence:
                          name: collision state
                          children:
                            - DetectCollision
                            - subtree: collision state
                      - timeout:
                          seconds: "${params.wall_timeout_s}"
                          child:
                            selector:
                              children:
                                - guard:
                                    name: map-informed while localized
                                    condition: not lost
                                    child: {FollowWallMapped: {target: 0.2}}
                                - FollowWall: {target: 0.2}
                      - sequence:
                          name: leave this wall
                          children:
                            - RecoverFromCollision: {back_up: 0.1}  # a random heading
                            - Drive: {forward: 0.25, seconds: 4}  # out into the open, until a bump
