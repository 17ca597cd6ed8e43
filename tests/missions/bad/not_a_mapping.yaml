- just
- a list

# expect: 1:1 not-a-mapping
