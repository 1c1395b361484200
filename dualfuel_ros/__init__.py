"""dualfuel_ros: combustion-phasing control of a diesel + natural-gas dual-fuel CI engine.

Layers, from the bottom up (a module imports only its own layer and those below it):

- :mod:`dualfuel_ros.engine`   the virtual engine (numpy and numba, no ROS)
- :mod:`dualfuel_ros.model`    the paper's control-oriented model and its fitting (no ROS)
- :mod:`dualfuel_ros.control`  EGR estimator, the control laws, the analyzer (no ROS, and no
  import of the plant's physics: the ECU knows the engine only from its engine file)
- :mod:`dualfuel_ros.cases`, :mod:`dualfuel_ros.plant_settings`  case files (no ROS)
- :mod:`dualfuel_ros.sim`      the closed loop without DDS, metrics, figures (no ROS)
- :mod:`dualfuel_ros.nodes`    thin rclpy nodes
- :mod:`dualfuel_ros.mcd`      the XCP slave and the A2L
- :mod:`dualfuel_ros.ros`      running, recording and watching the graph
- :mod:`dualfuel_ros.sweep`    sweep files and Dask sweeps
- :mod:`dualfuel_ros.studies`  the report's sections
- :mod:`dualfuel_ros.bench`    ``dualfuel bench``
"""

__version__ = "0.1.0"
