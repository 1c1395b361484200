"""Control laws of the paper; pure Python/numpy, no ROS.

EGR estimator (Eqn 69), adaptive feedback law (Eqns 23-41), model-based feedforward law (Eqn 71),
actuator limits and SOI quantisation, after W. Sui, J. Pulpeiro González and C. M. Hall,
"Modelling and Control of Combustion Phasing in Dual-Fuel Compression Ignition Engines".
"""
