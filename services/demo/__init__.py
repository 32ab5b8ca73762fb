"""`pleura demo`: the main job, as far as it is built."""
