"""Simulated ultrasound at the follower site: B-mode frames and objective acquisition validity,
computed from the ground-truth subject only (never from the fitted model)."""
