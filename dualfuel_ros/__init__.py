"""dualfuel_ros: combustion-phasing control of a diesel + natural-gas dual-fuel CI engine.

Layers (dependencies point downwards only):

- :mod:`dualfuel_ros.engine`  the virtual engine (numpy only, no ROS)
- :mod:`dualfuel_ros.model`   the paper's control-oriented model (no ROS)
- :mod:`dualfuel_ros.control` EGR estimator, adaptive and feedforward laws (no ROS)
- :mod:`dualfuel_ros.nodes`   thin rclpy nodes
- :mod:`dualfuel_ros.cases`   case files: parsing and validation (no ROS)
- :mod:`dualfuel_ros.orchestration` running the graph, recording, metrics, calibration, report,
  figures, benchmark (nodes never import it)
"""

__version__ = "0.1.0"
