"""Orchestration: calibration, case files, running the node graph, recording, metrics, figures."""
