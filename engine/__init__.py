"""The mission engine: mission files to py_trees trees, validation, the tick loop and traces."""
