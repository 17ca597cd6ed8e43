mission: set a key to the wrong type
blackboard:
  lost: {type: bool}
tree:
  set:
    lost: "yes please"

# expect: 6:12 key-type
