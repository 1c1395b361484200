"""``dualfuel bench``: how fast the plant and the node network run."""
