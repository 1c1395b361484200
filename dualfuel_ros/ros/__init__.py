"""Running, recording and watching the ROS graph; bags, MDF4, the live view."""
