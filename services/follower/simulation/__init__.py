"""MuJoCo simulation of the follower's world: the iiwa + probe scene and the patient's skin."""
