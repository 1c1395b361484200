"""One rclpy context (one DDS participant) per orchestrating process.

Graphs run one after another in the same process (``dualfuel report`` runs 13) create and destroy
their nodes in this context instead of creating a new context each time: with Fast DDS a
participant re-created in a living process is sometimes not discovered by peers in other
processes for seconds (measured here: one in six re-creations went unseen for its whole 2-s
life), while new nodes of an existing participant are discovered at once.
"""

from __future__ import annotations

import atexit

import rclpy
from rclpy.context import Context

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
