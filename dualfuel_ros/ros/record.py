"""``dualfuel record``: record topics of a running graph to a rosbag2, like ``ros2 bag record``.

Records until Ctrl-C, SIGTERM or ``--duration`` seconds, then closes the bag so that it is
complete (every message received is in it, the MCAP index and metadata.yaml are written).
Stamps are simulated time when a /clock is published, else the wall clock.
"""

from __future__ import annotations

import sys
import time
from datetime import datetime
from pathlib import Path

from rclpy.executors import SingleThreadedExecutor

from dualfuel_ros.ros.bag import BagRecorder
from dualfuel_ros.ros.context import spin, tool_context
from dualfuel_ros.ros.graph import in_process_args


def default_bag_name() -> str:
    """Return a bag folder name from the current time, as ``ros2 bag record`` names it."""
    return datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def record(output=None, topics=None, duration=None, stream=None, namespace: str = "") -> int:
    """Record ``topics`` (None: every topic) to ``output``; returns an exit status.

    With ``namespace``, relative topic names are resolved in it (as
    :func:`dualfuel_ros.nodes.topics.resolve` does) and only that graph's topics are recorded.
    """
    stream = stream or sys.stderr
    output = Path(output or default_bag_name())
    if output.exists():
        print(f"dualfuel record: error: {output} already exists", file=stream)
        return 2
    with tool_context() as ctx:
        t_start = time.monotonic()
        recorder = BagRecorder(output, topics, context=ctx, **in_process_args(namespace),
                               announce=lambda text: print(
                                   f"dualfuel record: [{time.monotonic() - t_start:6.2f} s] "
                                   f"{text}", file=stream, flush=True))
        executor = SingleThreadedExecutor(context=ctx)
        try:
            executor.add_node(recorder)
            what = "every topic" if topics is None else ", ".join(topics)
            print(f"dualfuel record: recording {what} to {output} (Ctrl-C to stop)", file=stream,
                  flush=True)
            spin(executor, duration=duration, period=0.05)
        finally:
            recorder.close()
            n = sum(recorder.counts.values())
            print(f"dualfuel record: wrote {n} messages on {len(recorder.counts)} topics to "
                  f"{output}", file=stream, flush=True)
            if recorder.missing():
                print(f"dualfuel record: never saw {', '.join(recorder.missing())}", file=stream)
            recorder.destroy_node()
            executor.shutdown()
    return 0
