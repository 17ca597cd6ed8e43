# The fallback: collects until six blocks are stored, starting from what the primary carried over.
mission: fallback
round: {duration_s: 120}
blackboard:
  blocks_stored: {type: int, default: 0, carry: true}
  started_with: {type: int, default: -1}
tree:
  sequence:
    children:
      - set: {started_with: {expr: blocks_stored}}
      - retry:
          attempts: 10
          child:
            sequence:
              children:
                - wait: 0.5
                - set: {blocks_stored: {expr: blocks_stored + 1}}
                - condition: blocks_stored >= 6
