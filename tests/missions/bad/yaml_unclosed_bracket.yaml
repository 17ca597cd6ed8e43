mission: broken
tree:
  sequence:
    children: [ {wait: 1}, {log: hi}
  name: main

# expect: 5:3 yaml-syntax
