"""The follower site's fixed camera views: the paper's baseline operator sees two of them."""
