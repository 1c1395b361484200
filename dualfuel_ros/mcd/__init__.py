"""Measurement and calibration access for ECU tools: the XCP slave, the A2L."""
