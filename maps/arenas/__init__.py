"""Bundled arenas (YAML package data)."""
