"""Thin rclpy nodes, one per executable: parameters, topics, timing. No physics here."""
