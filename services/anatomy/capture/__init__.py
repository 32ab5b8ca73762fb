"""Captures to one patient scan: files, depth projection, filtering, segmentation, merge."""
