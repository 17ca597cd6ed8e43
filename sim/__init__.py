"""The headless simulation of the challenge."""
