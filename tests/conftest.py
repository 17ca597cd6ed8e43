"""Shared test set-up: the toy leaves are registered for every test."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import toy_leaves  # noqa: F401  (registers the toy leaves)
