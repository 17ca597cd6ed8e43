"""Shared subtrees that missions include (YAML package data)."""
