"""The closed loop of a case without DDS, its metrics and figures (no ROS)."""
