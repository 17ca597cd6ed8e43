"""Bundled robot profiles (YAML package data)."""
