"""Simulated time as /clock carries it: whole nanoseconds (no ROS).

The plant publishes its engine time rounded to the nanosecond; the test bench schedules from
that stamp. The loop without DDS goes through the same rounding, so both see the same instants.
"""

from __future__ import annotations


def clock_split(seconds: float) -> tuple[int, int]:
    """(sec, nanosec) of a /clock message for ``seconds`` of simulated time."""
    return divmod(int(round(seconds * 1e9)), 1_000_000_000)


def clock_seconds(sec: int, nanosec: int) -> float:
    """Seconds of simulated time of a /clock stamp, as the nodes read it."""
    return sec + nanosec * 1e-9


def as_clocked(seconds: float) -> float:
    """``seconds`` after the round trip through a /clock message."""
    return clock_seconds(*clock_split(seconds))
