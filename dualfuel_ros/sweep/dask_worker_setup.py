"""Preload of the embedded cluster's worker processes: Ctrl-C is the sweep's business.

A Ctrl-C in the terminal reaches every process of the foreground group, the workers included.
The ``dualfuel sweep`` process stops the cluster in order and keeps the finished scenarios; a
worker that took the SIGINT itself would only die with a traceback first. So the workers ignore
it (``distributed`` calls :func:`dask_setup` in each worker process at start).
"""

from __future__ import annotations

import signal


def dask_setup(worker) -> None:
    """Ignore SIGINT in this worker process (the nanny still stops it with SIGTERM or close)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
