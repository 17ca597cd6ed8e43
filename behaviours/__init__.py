"""Skills and the py_trees leaves that expose them, one module per skill family.

Importing this package registers every leaf it defines (see `shelterbot.engine.registry`)."""

from . import drive, manipulation, navigation, perception  # noqa: F401  (registers their leaves)
