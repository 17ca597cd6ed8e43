mission: decorator without its setting
tree:
  timeout:
    child:
      wait: 1

# expect: 4:5 missing-field
