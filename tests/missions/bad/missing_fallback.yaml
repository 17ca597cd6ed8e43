mission: fallback file missing
fallback:
  mission: no_such_fallback.yaml
  when: "false"
tree: succeed

# expect: 3:12 missing-fallback
