"""The anatomy site: fits on request over Zenoh, models on disk, the offline commands."""
