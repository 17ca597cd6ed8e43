# A primary whose root fails: the fallback takes over (on_failure defaults to true).
mission: fails over
blackboard:
  blocks_stored: {type: int, default: 2, carry: true}
fallback: {mission: fallback.yaml}
tree:
  sequence:
    children:
      - wait: 0.3
      - fail
