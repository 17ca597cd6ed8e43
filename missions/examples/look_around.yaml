# Localize every tick while turning on the spot and driving a little, looking for blocks.
# Runs on the simulated robot: shelterbot run missions/examples/look_around.yaml --hal sim
mission: look around
description: Turn a full circle and drive ahead while the particle filter tracks the pose; log every block seen.
robot: rss2015
round: {duration_s: 30, deploy_before_end_s: 0}

blackboard:
  pose: {type: pose, description: the filter's estimate}
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  block_visible: {type: bool}
  block_colour: {type: str}
  block_bearing: {type: float}
  block_distance: {type: float}
  blocks_in_view: {type: int}
  sightings: {type: int, default: 0}

tree:
  parallel:
    name: look around
    policy: selected
    selected: [route]
    children:
      - repeat:
          child:
            sequence:
              memory: false
              children:
                - Localize: {particles: 600}
                - selector:
                    children:
                      - sequence:
                          children:
                            - DetectBlocks
                            - set: {sightings: {expr: sightings + 1}}
                      - succeed
      - sequence:
          name: route
          children:
            - Drive: {turn: 0.8, seconds: 8.0}
            - Drive: {forward: 0.15, seconds: 3.0}
            - log: "seen blocks on {sightings} ticks; pose {pose}"
