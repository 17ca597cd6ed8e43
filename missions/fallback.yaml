# The design document's second implementation: reflexive wall following (map-informed while the
# filter is healthy, purely reflexive otherwise), with the same block collection and shelter
# construction subtrees as the primary mission.
mission: fallback
description: Wall following with block collection on sight and construction at six blocks.
robot: rss2015
round: {duration_s: 600, deploy_before_end_s: 60}

params:
  blocks_per_tower: {type: int, default: 6, min: 1, max: 6, description: blocks that make a tower}

include: [shared/collect.yaml]

blackboard:
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  wall_state: {type: str}
  collect_after_s: {type: float, default: 0.0, description: "after a failed collection, follow walls until then"}

tree:
  parallel:
    name: fallback
    policy: selected
    selected: [tasks]
    children:
      - repeat:
          name: localization
          child: {Localize: {particles: 800}}
      - repeat:
          name: tasks
          child:
            selector:
              name: choose a task
              children:
                - sequence:
                    name: deploy time
                    children:
                      - condition: deploy_due and blocks_stored > 0
                      - subtree: shelter construction
                - sequence:
                    name: construct
                    children:
                      - condition: blocks_stored >= params.blocks_per_tower
                      - subtree: shelter construction
                - sequence:
                    name: collect
                    children:
                      - condition: not deploy_due and round_elapsed_s >= collect_after_s
                      - DetectBlocks
                      - BlockAwayFromSite
                      - selector:
                          memory: true
                          children:
                            - subtree: block collection
                            - sequence:
                                children:
                                  - set: {collect_after_s: {expr: round_elapsed_s + 12}}
                                  - MoveArm: {pose: stow}
                                  - fail
                - selector:
                    name: wall following
                    children:
                      - sequence:
                          name: collision state
                          children:
                            - DetectCollision
                            - subtree: collision state
                      - guard:
                          name: map-informed while localized
                          condition: not lost
                          child: {FollowWallMapped: {target: 0.2}}
                      - FollowWall: {target: 0.2}
