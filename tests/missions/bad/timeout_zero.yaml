mission: zero timeout
tree:
  timeout:
    seconds: 0
    child: {wait: 1}

# expect: 4:14 bad-value
