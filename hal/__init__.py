"""The hardware abstraction layer: typed device interfaces, robot profiles, and their backends."""
