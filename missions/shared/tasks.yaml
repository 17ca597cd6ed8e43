# The task branches the primary and fallback missions share: whatever moves the robot, it keeps a
# standing tower safe at deploy time, collects the blocks it sees and fetches those it saw before.
# The including mission declares `blocks_per_tower` and `rest_after_failure_s` under params and
# `collect_after_s` and `lost` on its blackboard.
description: The task branches shared by the primary and fallback missions.

include: [collect.yaml]

subtrees:
  keep the tower standing:
    description: At deploy time with a tower standing, stand still rather than release a part load beside it.
    tree:
      sequence:
        name: keep the tower standing
        children:
          - condition: deploy_due and towers_built > 0 and blocks_stored < params.blocks_per_tower
          - Drive: {seconds: 2}  # stand still

  collect:
    description: >-
      Collect a block in view (not one at a tower, not one given up twice) while the hopper has room;
      after a failure, leave that block alone for `rest_after_failure_s` (others are collected), and
      after failure on failure, all collection.
    tree:
      sequence:
        name: collect
        children:
          - condition: not deploy_due
          - DetectBlocks  # remembered for later (routed round) even with the hopper full
          - condition: blocks_stored < params.blocks_per_tower  # full: a block more falls out of its column
          - condition: round_elapsed_s >= collect_after_s  # all collection rests after failure on failure
          - BlockAwayFromSite  # not the tower already standing at the site
          - BlockNotGivenUp: {rest: "${params.rest_after_failure_s}"}  # failed just now, or twice: find another
          - selector:
              memory: true  # a collection once started finishes, or gives up
              children:
                - subtree: block collection
                - sequence:
                    name: give this block a rest
                    children:
                      - GiveUpBlock
                      - MoveArm: {pose: stow}
                      - selector:
                          children:
                            - inverter: {child: CollectionsFailedLately}
                            - set: {collect_after_s: {expr: round_elapsed_s + params.rest_after_failure_s}}
                      - fail

  fetch:
    description: While localized and with room in the hopper, fetch a block seen before and left (the block memory).
    tree:
      sequence:
        name: fetch
        children:
          - condition: not lost and not deploy_due and round_elapsed_s >= collect_after_s and blocks_stored < params.blocks_per_tower
          - subtree: fetch a block seen before
