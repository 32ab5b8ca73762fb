"""ribs."""
