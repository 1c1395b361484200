"""Ctrl-C and SIGTERM delivered where they are safe.

Python raises ``KeyboardInterrupt`` wherever the main thread is when the signal arrives. While an
executor runs a subscription callback, that can be inside rclpy's C++ code (deserialising a
message), which turns the interrupt into an unrelated ``TypeError: Unable to convert function
return value to a Python type!`` with a traceback instead of a clean stop. So:

- the ``dualfuel`` command calls :func:`install`; a signal that arrives while an executor spins
  (:func:`spin_once`) is only noted and raised as ``KeyboardInterrupt`` once ``spin_once`` has
  returned; anywhere else (calibration, writing figures) it is raised at once as usual;
- a node executable calls :func:`install` with ``always_defer=True`` and starts rclpy without
  its own handlers (``SignalHandlerOptions.NO``): a signal is only noted, raised when a spin
  returns (:func:`spin_until`), and the context is shut down after that. rclpy's handler would
  shut the context down from the signal handler, under a callback that may be running.

This module imports no ROS; it only knows signals.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)

_pending: list[int] = []
_state = {"defer": 0, "always": False}


def _on_signal(signum, frame):
    if _state["defer"] or _state["always"]:
        _pending.append(signum)
        return
    raise KeyboardInterrupt


def install(always_defer: bool = False) -> dict:
    """Handle SIGINT and SIGTERM as described above (main thread only).

    Returns the handlers replaced, for :func:`restore`.
    """
    _state["always"] = always_defer
    _pending.clear()
    return {s: signal.signal(s, _on_signal) for s in SIGNALS}


def restore(previous: dict) -> None:
    """Put back the handlers :func:`install` replaced."""
    for s, handler in previous.items():
        signal.signal(s, handler)
    _state["always"] = False


def requested() -> bool:
    """Tell whether a SIGINT or SIGTERM has been noted and not yet raised."""
    return bool(_pending)


def check() -> None:
    """Raise the ``KeyboardInterrupt`` of a noted signal, if any."""
    if _pending:
        _pending.clear()
        raise KeyboardInterrupt


@contextmanager
def deferred():
    """Signals inside the block are noted, and raised when the block ends."""
    _state["defer"] += 1
    try:
        yield
    finally:
        _state["defer"] -= 1
    if not _state["defer"]:
        check()


def spin_once(executor, timeout_sec: float) -> None:
    """``executor.spin_once`` with a signal raised only after the callback it ran has finished."""
    with deferred():
        executor.spin_once(timeout_sec=timeout_sec)


def spin_until(executor, future, timeout_sec: float) -> None:
    """Spin ``executor`` until ``future`` is done or ``timeout_sec`` s have passed.

    ``executor.spin_until_future_complete``: every callback that becomes ready in that time
    runs inside the executor's own loop (rclpy's EventsExecutor: in C++), with no return to the
    caller per message; a signal is raised only after it returns, as with :func:`spin_once`. A
    ``future`` that is never completed spins for the whole ``timeout_sec``.
    """
    with deferred():
        executor.spin_until_future_complete(future, timeout_sec=timeout_sec)
