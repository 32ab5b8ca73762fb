"""The site runtime: one Zenoh session per site, its publishers and subscriptions (site.py)."""
