"""Foundations every layer may use: diagnostics that name a file, line and column, located YAML, and
the Foxglove message helpers. Nothing here imports another shelterbot folder."""
