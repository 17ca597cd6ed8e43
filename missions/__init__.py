"""Bundled mission files (YAML package data)."""
