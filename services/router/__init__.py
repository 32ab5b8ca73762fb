"""A Zenoh router for multi-machine set-ups."""
