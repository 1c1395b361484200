"""One rclpy context (one DDS participant) per orchestrating process.

Graphs run one after another in the same process (``dualfuel report`` runs 13) create and destroy
their nodes in this context instead of creating a new context each time: with Fast DDS a
participant re-created in a living process is sometimes not discovered by peers in other
processes for seconds (measured here: one in six re-creations went unseen for its whole 2-s
life), while new nodes of an existing participant are discovered at once.

A one-node tool (``dualfuel live``, ``record``, ``echo``) has a context of its own instead
(:func:`tool_context`) and spins with :func:`spin`.
"""

from __future__ import annotations

import atexit
import time
from contextlib import contextmanager

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException

from dualfuel_ros import interrupts

_context: Context | None = None


def shared_context() -> Context:
    """Return the process's context, initialised on first use and shut down at exit.

    After Ctrl-C (rclpy's signal handler shuts contexts down) a new one is created.
    """
    global _context
    if _context is None or not _context.ok():
        ctx = Context()
        rclpy.init(context=ctx)
        atexit.register(rclpy.try_shutdown, context=ctx)
        _context = ctx
    return _context


@contextmanager
def tool_context():
    """Give a one-node tool (``dualfuel live``, ``record``, ``echo``) its own context.

    The tool's process runs one graph client for its whole life, so it has a context (one DDS
    participant) of its own, shut down when the block ends. Ctrl-C and SIGTERM (a
    ``KeyboardInterrupt``, raised between callbacks by :func:`dualfuel_ros.interrupts.spin_once`)
    and an external shutdown end the block as the tool's normal end: the tool's own ``finally``
    inside it closes what it opened, and the code after the block runs.
    """
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown(context=ctx)


def spin(executor, until=None, duration: float | None = None, period: float = 0.1) -> bool:
    """Spin ``executor`` until ``until()`` is true or ``duration`` s have passed (None: forever).

    Each turn waits at most ``period`` s. Returns whether ``until()`` became true (False after
    ``duration``; a signal raises ``KeyboardInterrupt`` for :func:`tool_context`).
    """
    t0 = time.monotonic()
    while not (until is not None and until()):
        if duration is not None and time.monotonic() - t0 >= duration:
            return False
        interrupts.spin_once(executor, period)
    return True
