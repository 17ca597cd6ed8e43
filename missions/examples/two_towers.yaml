# Two towers side by side as a low wall, written from docs/authoring.md: collect, build the first
# tower at the site, keep collecting, then reverse in beside the first tower and release the second,
# its columns in line with the first's. The shared subtrees come from the bundled library.
mission: two towers
description: Build two towers of `blocks_per_tower` side by side at the site, a low wall of four columns.
robot: rss2015
round: {duration_s: 600, deploy_before_end_s: 45}

params:
  blocks_per_tower: {type: int, default: 3, min: 1, max: 6, description: blocks in each of the two towers}

include: [shelterbot:shared/collect.yaml]

blackboard:
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  collect_after_s: {type: float, default: 0.0, description: "after a failed collection, explore until then"}

subtrees:
  second tower:
    description: Reverse in beside the first tower and release, the columns in line with the first's.
    tree:
      sequence:
        name: second tower
        children:
          - MoveArm: {pose: stow}
          - ChooseSite: {beside_last: true, spacing: 0.12, back_in: 0.4}
          - retry:
              attempts: 3
              child:
                sequence:
                  memory: false
                  children:
                    - inverter: {child: DetectCollision}
                    - sequence:
                        children:
                          - PlanPath: {planner: rrt, avoid_blocks: true}
                          - FollowPath: {max_speed: 0.25}
                          - TurnToGoal: {tolerance: 0.03}
          - Drive: {forward: -0.1, seconds: 4.0}  # straight back the 0.4 m into the stop
          - DeployTower: {distance: 0.35}
          - log: "second tower released beside the first"

tree:
  parallel:
    name: two towers
    policy: selected
    selected: [tasks]
    children:
      - repeat:
          name: localization
          child: {Localize: {particles: 800}}
      - subtree: hopper flipper
      - repeat:
          name: tasks
          child:
            selector:
              name: choose a task
              children:
                - sequence:
                    name: the first tower
                    children:
                      - condition: towers_built == 0 and (blocks_stored >= params.blocks_per_tower or (deploy_due and blocks_stored > 0))
                      - subtree: shelter construction
                - sequence:
                    name: the second tower
                    children:
                      - condition: towers_built == 1 and (blocks_stored >= params.blocks_per_tower or (deploy_due and blocks_stored > 0))
                      - subtree: second tower
                - sequence:
                    name: collect
                    children:
                      - condition: towers_built < 2 and not deploy_due and round_elapsed_s >= collect_after_s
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
                - sequence:
                    name: explore
                    children:
                      - condition: towers_built < 2
                      - ChooseExplorationGoal
                      - recovery:  # a bump is recovered from here, on the way to this goal, not by choosing another
                          retries: 3
                          child: {subtree: plan and follow}
                          recover:
                            selector:
                              children:
                                - sequence:  # after a bump: back up, turn, re-localize
                                    children:
                                      - condition: collision
                                      - subtree: collision state
                                - RecoverFromCollision: {back_up: 0.0}  # else turn only
                - sequence:
                    name: nowhere to go
                    children:  # no goal or no plan from here: back off, turn, and choose again
                      - condition: towers_built < 2
                      - RecoverFromCollision: {back_up: 0.1}
                - succeed
