"""test_bench: plays a case file's schedule, one set of demands per engine cycle.

On every /clock message (one per cycle, from the plant) it publishes the reference CA50 and the
operating-point demands (speed, intake-manifold state, fuelling, EGR command) for that instant.
It owns the characteristic ``CA50_ref_offset`` (dualfuel_ros/control/characteristics.py): a
calibration event on ``ecu/calibration`` sets it from the next /clock on, and
``/control/ca50_ref`` is the case's reference plus that offset, for every controller. It also
answers calibration events that no node owns (unknown names, malformed JSON) with a warning on
/diagnostics.
Run it alone with::

    ros2 run dualfuel_ros test_bench --ros-args -p case_file:=config/cases/case1.yaml
"""

from __future__ import annotations

from pathlib import Path

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from dualfuel_ros.cases import load_case
from dualfuel_ros.control.characteristics import CHARACTERISTICS
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import (
    CYCLE_PUB_QOS,
    CalibrationInput,
    CycleGc,
    CycleSubscription,
    Health,
    clock_value,
    float_bytes,
    run_node,
    str_param,
)
from dualfuel_ros.resources import config_path
from dualfuel_ros.simtime import clock_seconds


def resolve_case(path: str) -> Path:
    """Find a case file: the path as given, else a name in the package's ``config/cases/``.

    Parameters
    ----------
    path : str
        A file path, or the name of a case file in ``config/cases/`` with or without ``.yaml``.

    Returns
    -------
    pathlib.Path
        The case file.

    Raises
    ------
    ValueError
        If neither the path nor a file of that name in ``config/cases/`` exists.
    """
    p = Path(path)
    if p.is_file():
        return p
    for candidate in (config_path("cases", path), config_path("cases", f"{path}.yaml")):
        if candidate.is_file():
            return candidate
    raise ValueError(f"case_file {path!r} not found (looked in the current folder and "
                     f"{config_path('cases')})")


class EngineTestBenchNode(Node):
    """The engine test bench node (see the module docstring).

    Its reference and demands go out as serialised std_msgs/Float64 (:func:`float_bytes`); alone
    in a process it collects garbage after each cycle's demands (:class:`CycleGc`).
    """

    CYCLE_GC = True

    def __init__(self, **kwargs):
        super().__init__("test_bench", **kwargs)
        name = str_param(self, "case_file", "case1.yaml", "case file to play (path, or a name in "
                         "config/cases/)")
        self.case = load_case(resolve_case(name))
        self.pub_ref = self.create_publisher(Float64, topics.CA50_REF, CYCLE_PUB_QOS)
        self.pub = {k: self.create_publisher(Float64, t, CYCLE_PUB_QOS)
                    for k, t in topics.DEMAND.items()}
        self.sub = CycleSubscription(self, Clock, topics.CLOCK, self._on_clock, raw=True)
        self.cycle = 0
        self.calibration = CalibrationInput(
            self, [n for n, c in CHARACTERISTICS.items() if c.owner == "test_bench"],
            catch_all=True)
        self.health = Health(self)
        self.health.set("ok", f"playing {self.case.name}: {self.case.description}",
                        case=self.case.name)

    def _on_clock(self, raw: bytes):
        t = clock_seconds(*clock_value(raw))
        if self.calibration.apply(self.cycle, t):
            self.health.values.update({f"calibration.{k}": repr(v)
                                       for k, v in self.calibration.state.values.items()})
        offset = self.calibration.state["CA50_ref_offset"]
        self.pub_ref.publish(float_bytes(self.case.value("ca50_ref", t) + offset))
        for key, value in self.case.demand_at(t).items():
            self.pub[key].publish(float_bytes(value))
        self.cycle += 1
        self.health.values.update(cycle=str(self.cycle), time=f"{t:.3f}")
        CycleGc.between_cycles(self)


def main(args=None):
    """Run the test bench node until shutdown; return the exit status."""
    return run_node(EngineTestBenchNode, "test_bench", args)


if __name__ == "__main__":
    raise SystemExit(main())
