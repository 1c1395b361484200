"""Plumbing shared by the nodes: QoS, parameter declaration, diagnostics, the main() pattern."""

from __future__ import annotations

import sys
from typing import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from dualfuel_ros import interrupts
from dualfuel_ros.model.coefficients import PARAMETER_NAMES, ModelCoefficients, load_coefficients
from dualfuel_ros.nodes import topics
from dualfuel_ros.resources import config_path

HISTORY_DEPTH = 1000

CYCLE_PUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Per-cycle publishers: reliable, and transient-local so that a subscriber matched a little late
(a node in another process still starting) still receives every cycle from the first."""

CYCLE_SUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Per-cycle subscriptions between the package's nodes: reliable and transient-local, so no cycle is
lost while the graph is still connecting. A node of yours that replaces one of ours publishes
with :data:`CYCLE_PUB_QOS` (reliable, transient-local); one that only listens may use any QoS."""

COMMAND_SUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
"""The plant's /engine/soi_cmd input: reliable and volatile, so that any controller, including one
publishing with rclpy's default QoS, can drive the injector."""

DIAGNOSTICS_PERIOD = 1.0
"""Seconds (wall clock) between routine /diagnostics reports; changes are reported at once."""

STEADY = ClockType.STEADY_TIME


def steady_clock() -> Clock:
    """A wall clock for timers that must run while simulated time stands still."""
    return Clock(clock_type=STEADY)


def float_param(node: Node, name: str, default: float, description: str, lo: float, hi: float,
                unit: str = "") -> float:
    """Declare a double parameter with a range; returns its value (from overrides or default).

    The nodes read their parameters once, at start, so every parameter is declared read-only:
    a run-time ``set`` is refused by rclpy with "parameter is read-only" instead of being
    silently ignored."""
    desc = ParameterDescriptor(
        description=f"{description}{f' [{unit}]' if unit else ''}", read_only=True,
        floating_point_range=[FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)])
    return node.declare_parameter(name, float(default), desc).value


def int_param(node: Node, name: str, default: int, description: str, lo: int, hi: int) -> int:
    desc = ParameterDescriptor(description=description, read_only=True,
                               integer_range=[IntegerRange(from_value=int(lo), to_value=int(hi), step=1)])
    return node.declare_parameter(name, int(default), desc).value


def bool_param(node: Node, name: str, default: bool, description: str) -> bool:
    return node.declare_parameter(name, bool(default),
                                  ParameterDescriptor(description=description, read_only=True)).value


def str_param(node: Node, name: str, default: str, description: str, choices=None) -> str:
    text = description + (f" (one of: {', '.join(choices)})" if choices else "")
    value = node.declare_parameter(name, default, ParameterDescriptor(description=text, read_only=True)).value
    if choices and value not in choices:
        raise ValueError(f"parameter {name}={value!r} must be one of {', '.join(choices)}")
    return value


COEFFICIENT_RANGES = {
    "c1": (-1.0, 1.0), "c2": (1e-9, 1.0), "c3": (-5.0, 5.0), "c4": (-5.0, 5.0),
    "c5": (0.0, 1e6), "c6": (-5.0, 5.0), "c8": (-10.0, 10.0), "c9": (-5.0, 5.0),
    "c10": (-5.0, 5.0), "c11": (0.0, 100.0), "k_c": (1.0001, 2.0), "x_r_mean": (0.0, 0.5),
}
"""Ranges of the model-coefficient parameters: generous, but excluding values for which Eqn 22
is meaningless (k_c <= 1, negative burn term)."""


def declare_model_coefficients(node: Node, default_file: str = "model_calibrated.yaml") -> ModelCoefficients:
    """Declare c1 ... c11, k_c, x_r_mean as parameters, defaulting to ``config/params/<file>``
    (override with ``--params-file config/params/model_paper.yaml`` or ``-p c5:=...``)."""
    defaults = load_coefficients(config_path("params", default_file))
    values = {}
    for name in PARAMETER_NAMES:
        lo, hi = COEFFICIENT_RANGES[name]
        values[name] = float_param(node, name, getattr(defaults, name),
                                   f"CA50 model coefficient {name} (Eqn 22; Table 3 layout, bar, K, rpm)",
                                   lo, hi)
    return ModelCoefficients(**values)


class Health:
    """A node's health on /diagnostics: level, message and key values, published on change and
    every DIAGNOSTICS_PERIOD seconds."""

    LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN, "error": DiagnosticStatus.ERROR,
              "stale": DiagnosticStatus.STALE}

    def __init__(self, node: Node, hardware_id: str = "dualfuel_ros"):
        self.node = node
        self.hardware_id = hardware_id
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.level, self.message = "ok", "starting"
        self.values: dict[str, str] = {}
        self.timer = node.create_timer(DIAGNOSTICS_PERIOD, self.publish, clock=steady_clock())

    def set(self, level: str, message: str, **values) -> None:
        changed = (level, message) != (self.level, self.message)
        self.level, self.message = level, message
        self.values.update({k: str(v) for k, v in values.items()})
        if changed:
            if level in ("warn", "error"):
                self.node.get_logger().warning(message)
            self.publish()

    def publish(self) -> None:
        status = DiagnosticStatus(level=self.LEVELS[self.level], name=self.node.get_fully_qualified_name(),
                                  message=self.message, hardware_id=self.hardware_id,
                                  values=[KeyValue(key=k, value=v) for k, v in sorted(self.values.items())])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)


def run_node(factory: Callable[..., Node], name: str, args=None) -> int:
    """The demo_nodes_py main() pattern: init, spin, catch Ctrl-C and external shutdown.

    A parameter outside its declared range or of the wrong type, or any other invalid
    configuration, ends the node with one line on stderr and exit status 2.
    """
    # Ctrl-C / SIGTERM: rclpy's handler (chained to this one) shuts the context down and spin
    # returns between callbacks, never with an interrupt raised inside one
    interrupts.install(always_defer=True)
    try:
        rclpy.init(args=args)
    # rcl failures arrive as RCLError, which rclpy does not export; its base class RuntimeError
    # is public (rclpy's Context.init raises RuntimeError itself for other start-up errors)
    except RuntimeError as exc:  # e.g. a --params-file that is not valid YAML
        print(f"{name}: error: cannot start: {exc}", file=sys.stderr)
        return 2
    node = None
    try:
        if not interrupts.requested():
            node = factory()
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:  # rcl's RCLError among them
        if not interrupts.requested():  # the context was shut down while the node was being built
            raise
    except (InvalidParameterValueException, InvalidParameterTypeException, ValueError) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
