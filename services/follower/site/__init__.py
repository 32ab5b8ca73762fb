"""The follower site on Zenoh: the 1 kHz loop that feeds commands to the core."""
