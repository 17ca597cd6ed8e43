# Primary with a fallback: switches when `plan_failures >= 3`, carrying `blocks_stored`.
mission: primary
round: {duration_s: 120}
blackboard:
  blocks_stored: {type: int, default: 0, carry: true, description: kept across the switch}
  plan_failures: {type: int, default: 0}
  halts: {type: int, default: 0}
fallback:
  mission: fallback.yaml
  when: plan_failures >= 3
tree:
  parallel:
    policy: all
    children:
      - sequence:
          children:
            - set: {blocks_stored: 2}
            - repeat:
                child:
                  sequence:
                    children:
                      - wait: 1.0
                      - set: {plan_failures: {expr: plan_failures + 1}}
      - ToyRunFor: {ticks: 100000}
