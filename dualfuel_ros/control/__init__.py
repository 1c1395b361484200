"""Control laws: EGR estimator (Eqn 69), adaptive feedback law (Eqns 23-41), model-based
feedforward law (Eqn 71), actuator limits and SOI quantisation. Pure Python/numpy, no ROS."""
