"""Example missions (YAML package data)."""
