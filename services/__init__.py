"""pleura's sites: leader, follower, anatomy, the VF library, and the shared site runtime."""

__version__ = "0.1.0"
