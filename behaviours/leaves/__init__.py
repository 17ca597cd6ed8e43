"""The py_trees leaves missions name. Each reads its declared ports, calls its skills and writes its
ports; LEAF_MODULES is the list of modules whose leaves register on import."""

from importlib import import_module

LEAF_MODULES = (
    "open_loop",
    "vision",
    "localization",
    "mapping",
    "goals",
    "paths",
    "collisions",
    "walls",
    "blocks",
    "manipulation",
)

for _name in LEAF_MODULES:
    import_module(f"{__name__}.{_name}")
