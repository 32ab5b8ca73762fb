"""The follower's pure core: one control cycle composed from safety, validation and fixtures."""
