"""The mission loader's parts: files and includes, declarations, nodes, subtrees (see `engine.loader`)."""
