# A small mission made only of built-in nodes: it runs with no robot attached (`--hal clock`).
# It shows the file format's parts: params, a typed blackboard, a reusable subtree, decorators,
# conditions and the round's deploy time.
mission: patrol
description: Visit four checkpoints in turn, counting laps, and report when the round's deploy time comes.
robot: rss2015
round:
  duration_s: 120
  deploy_before_end_s: 20

params:
  laps:
    type: int
    default: 3
    min: 1
    description: laps to finish before the mission succeeds
  dwell_s:
    type: float
    default: 2.0
    min: 0
    unit: s
    description: time spent at each checkpoint

blackboard:
  laps_done: {type: int, default: 0, description: completed laps, carry: true}
  checkpoint: {type: int, default: 0, description: the checkpoint being visited}

subtrees:
  visit:
    description: Dwell at a checkpoint, then move on to the next one.
    params:
      dwell_s: {type: float, default: 1.0}
    tree:
      sequence:
        name: visit checkpoint
        children:
          - log: "at checkpoint {checkpoint}"
          - timeout:
              seconds: 30
              child:
                wait: ${args.dwell_s}
          - set: {checkpoint: {expr: (checkpoint + 1) % 4}}

tree:
  sequence:
    name: patrol
    memory: false  # reactive: the deploy-time check runs every tick, before the laps
    children:
      - selector:
          name: before deploy time
          children:
            - condition: not deploy_due
            - sequence:
                name: give up
                children:
                  - log: {message: "deploy time: {laps_done} laps done", level: warning}
                  - fail
      - sequence:
          name: laps
          children:
            - repeat:
                times: ${params.laps}
                child:
                  sequence:
                    name: lap
                    children:
                      - repeat:
                          times: 4
                          child:
                            subtree: {use: visit, params: {dwell_s: "${params.dwell_s}"}}
                      - set: {laps_done: {expr: laps_done + 1}}
            - condition: laps_done >= params.laps
            - log: "patrol finished after {laps_done} laps"
