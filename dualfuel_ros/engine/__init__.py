"""The virtual dual-fuel engine (the plant). numpy only, no ROS; deterministic given a seed."""
