mission: bind a parameter the subtree lacks
subtrees:
  approach:
    params:
      speed: {type: float, default: 0.1}
    tree: {wait: "${args.speed}"}
tree:
  subtree:
    use: approach
    params: {sped: 0.2}

# expect: 10:14 unknown-param
