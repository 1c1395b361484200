"""dualfuel_ros: combustion-phasing control of a diesel + natural-gas dual-fuel CI engine.

Layers (dependencies point downwards only, see DESIGN.md section 2):

- :mod:`dualfuel_ros.engine`  the virtual engine (numpy only, no ROS)
- :mod:`dualfuel_ros.model`   the paper's control-oriented model (no ROS)
- :mod:`dualfuel_ros.control` EGR estimator, adaptive and feedforward laws (no ROS)
- :mod:`dualfuel_ros.nodes`   thin rclpy nodes
- :mod:`dualfuel_ros.bench`   orchestration, recording, metrics, figures
"""

__version__ = "0.1.0"
