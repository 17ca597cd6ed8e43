# A mission that keeps running: for the signal and kill -9 tests (run it with --realtime).
mission: long wait
round: {duration_s: 600}
blackboard:
  count: {type: int, default: 0}
tree:
  parallel:
    policy: all
    children:
      - wait: {name: long wait, seconds: 500}
      - repeat:
          child:
            sequence:
              children:
                - set: {count: {expr: count + 1}}
                - wait: 0.1
