# The design document's first implementation: localization every tick; RRT exploration with goal
# dispersion; block collection the moment a block is seen; shelter construction at six blocks (and
# whatever the hopper holds when the round's deploy time comes, unless a tower stands already: then
# it stands still, rather than risk that tower for a part one); the collision state from any task;
# mapping of unknown walls. Before exploring further it fetches the blocks it has seen and left.
# After a release before the deploy time it goes back to exploring and collecting.
mission: primary
description: Explore with RRT on a localized robot, collect blocks on sight, build a 3x2 tower at the site.
robot: rss2015
round: {duration_s: 600, deploy_before_end_s: 60}

params:
  blocks_per_tower: {type: int, default: 6, min: 1, max: 6, description: blocks that make a tower}
  rest_after_failure_s: {type: float, default: 12.0, min: 0, unit: s, description: "after a failed collection, how long that block is left alone"}

include: [shared/tasks.yaml]

fallback:
  mission: fallback.yaml
  when: localization_lost_s > 15  # lost for long: the reflexive second implementation takes over
  on_failure: true

blackboard:
  pose_cov: {type: list}
  lost: {type: bool, carry: true}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  mapped_walls: {type: int, default: 0}
  collect_after_s: {type: float, default: 0.0, description: "after failed collections one on another, explore until then"}

tree:
  parallel:
    name: primary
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
                      - subtree: shelter construction
                - subtree: keep the tower standing
                - sequence:
                    name: construct
                    children:
                      - condition: blocks_stored >= params.blocks_per_tower
                      - subtree: shelter construction
                - subtree: collect
                - subtree: fetch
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
                                - sequence:  # after a bump: back up, turn, re-localize
                                    children:
                                      - condition: collision
                                      - subtree: collision state
                                - RecoverFromCollision: {back_up: 0.0}  # else turn only
                - sequence:
                    name: nowhere to go
                    children:  # no goal or no plan from here: back off, turn, and choose again
                      - RecoverFromCollision: {back_up: 0.1}
                      - ResetLocalization: {around_estimate: true, spread: 0.1}
