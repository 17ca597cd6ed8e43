"""The `shelterbot` command line and the tools behind it."""
