mission: tabs
tree:
	wait: 1

# expect: 3:1 yaml-syntax
