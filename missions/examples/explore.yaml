# Explore the arena the first implementation's way: localize every tick; pick a goal far from the
# earlier ones, plan to it with RRT (BFS when RRT fails), follow the path and replan when strayed;
# on a collision back up, turn and spread the filter's particles around its estimate (the document
# spreads them over the whole map; a bump rarely means the robot is lost).
mission: explore
description: RRT exploration with goal dispersion, path following, replanning and the collision state.
robot: rss2015
round: {duration_s: 90, deploy_before_end_s: 0}

params:
  goals: {type: int, default: 4, min: 1, description: goals to reach before the mission succeeds}

blackboard:
  pose: {type: pose}
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  goal: {type: pose}
  path: {type: path}
  planner: {type: str}
  plan_failures: {type: int, default: 0}
  strayed: {type: bool}
  blocked: {type: bool}
  collision: {type: bool}
  goals_reached: {type: int, default: 0}
  mapped_walls: {type: int, default: 0}

subtrees:
  collision state:
    description: Back up, turn to a random heading, and start localization afresh.
    tree:
      sequence:
        children:
          - RecoverFromCollision
          - ResetLocalization: {around_estimate: true, spread: 0.2}

tree:
  parallel:
    name: explore
    policy: selected
    selected: [goals]
    children:
      - repeat:
          child:
            sequence:
              memory: false
              children:
                - Localize: {particles: 800}
                - selector:
                    children:
                      - MapUnknownObstacles
                      - succeed
      - repeat:
          name: goals
          times: ${params.goals}
          child:
            retry:
              attempts: 5
              child:
                sequence:
                  name: go to a new goal
                  children:
                    - ChooseExplorationGoal
                    - retry:
                        attempts: 4
                        child:
                          selector:
                            memory: true  # once recovering, finish the recovery
                            children:
                              - sequence:
                                  name: plan and follow
                                  memory: false
                                  children:
                                    - inverter:
                                        child: {DetectCollision: {}}
                                    - sequence:
                                        children:
                                          - PlanPath: {planner: rrt}
                                          - FollowPath: {max_speed: 0.3}
                              - sequence:
                                  name: recover  # after a bump, a stray, a blocked way or a failed plan
                                  children:
                                    - selector:
                                        children:
                                          - sequence:  # after a bump: back up, turn, re-localize
                                              children:
                                                - condition: collision
                                                - subtree: collision state
                                          - RecoverFromCollision: {back_up: 0.0}  # else turn only
                                    - fail
                    - set: {goals_reached: {expr: goals_reached + 1}}
                    - log: "goal {goals_reached} reached"
