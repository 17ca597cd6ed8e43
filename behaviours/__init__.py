"""What the robot can do: `skills/` (plain Python over the HAL interfaces and the world model, no
py_trees) and `leaves/` (the thin py_trees leaves that expose them to missions).

Importing this package registers every leaf (it is the `shelterbot.leaves` entry point)."""

from . import leaves  # noqa: F401  (registers the leaves)
