"""shelterbot: a behaviour-tree mission engine for the RSS Grand Challenge shelter-building robot."""

__version__ = "0.1.0"
