"""The paper's control-oriented combustion-phasing model (Eqns 1-22) and its calibration.

numpy/scipy only, no ROS. Pressures in bar, temperatures in K, angles in CAD aTDC, speed in rpm,
fractions 0-1. See :mod:`dualfuel_ros.model.combustion` for the equations and
:mod:`dualfuel_ros.model.coefficients` for coefficient sets (Table 3).
"""

from dualfuel_ros.model.coefficients import ModelCoefficients, load_coefficients  # noqa: F401
