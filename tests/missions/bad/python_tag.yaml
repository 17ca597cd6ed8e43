mission: !!python/object/apply:os.system ["echo owned"]
tree: succeed

# expect: 1:10 yaml-tag
