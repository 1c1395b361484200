"""The recorder -> Foxglove bridge hand-off of ``dualfuel run --live`` (no rclpy here).

``dualfuel run`` already has one DDS reader of every topic of the graph: its bag recorder
(:class:`dualfuel_ros.ros.bag.BagRecorder`). With ``--live`` the recorder also hands each
message it receives, as the CDR bytes it writes to the bag, to the bridge process
(``dualfuel live --source stdin``) through that process's stdin, so the bridge needs no DDS
reader of the graph's topics: a publish on the ECU's critical path (IVC data, demands, the
estimator, the SOIs) has no reader more than without ``--live``, and no thread of the bridge
wakes per message.

:class:`FeedWriter` (the graph's process) keeps each message in a list (one append: the only
work in the ECU's IVC -> SOI window) and writes them as one batch with the first message after
an SOI command (``.../engine/soi_cmd``): that one was published after the SOI command, so the
plant, which received the SOI command at the same moment as the recorder, has had it first; or
when :data:`FLUSH_MAX` s passed without an SOI. ``defer`` (``dualfuel run --live``:
``nodes.common.AfterSoi.run``) holds that write, in a graph run in one process, until the plant
has booked the SOI command in flight, like the nodes' own work that no SOI needs. The pipe is
non-blocking: a bridge that reads too slowly never holds up the recorder; beyond
:data:`BUFFER_MAX` bytes waiting, a batch's messages are dropped (counted in
:attr:`FeedWriter.dropped`), never a topic's announcement.
:func:`parse` (the bridge) splits what it read into records, and :class:`SendPacer` tells it
when it may send them: only in the first :data:`SEND_SHARE` of the interval after an SOI
command, so that a bridge (or a viewer) that got the CPU late does not do its work in the next
cycle's IVC -> SOI window.

Record: ``HEADER`` (kind ``b"A"`` announce / ``b"M"`` message, topic length, data length,
stamp in ns: the recorder's wall clock at receipt), then the topic name (UTF-8), then the data
(announce: the ROS message type name, e.g. ``std_msgs/msg/Float64``; message: the CDR bytes).
"""

from __future__ import annotations

import fcntl
import math
import os
import statistics
import struct
import time
from collections import deque

HEADER = struct.Struct("<cHIQ")
ANNOUNCE, MESSAGE = b"A", b"M"

SOI_SUFFIX = "/engine/soi_cmd"
"""Topics whose message ends a batch (the SOI commands, one per cylinder)."""

FLUSH_MAX = 0.5
"""Most wall seconds a record waits without an SOI command (a graph with no driving controller)."""

BUFFER_MAX = 8 << 20
"""Bytes that may wait for the bridge to read before a batch's messages are dropped."""

PIPE_SIZE = 1 << 20
"""Pipe capacity asked for (Linux ``F_SETPIPE_SZ``; about 5 s of a one-cylinder graph)."""

ACTIVE: FeedWriter | None = None
"""The feed of this process's ``dualfuel run --live`` (set by ``live.LiveProcess`` while it
runs); each recorder created meanwhile hands its messages to it."""


def is_soi(topic: str) -> bool:
    """Return whether ``topic`` is an SOI command (``/engine/soi_cmd``, ``/X/cyl2/engine/...``)."""
    return topic.endswith(SOI_SUFFIX)


def record(kind: bytes, topic: str, data: bytes, stamp: int = 0) -> bytes:
    """Return one record's bytes."""
    name = topic.encode()
    return HEADER.pack(kind, len(name), len(data), stamp) + name + data


def parse(buf: bytearray) -> list[tuple[bytes, str, bytes, int]]:
    """Split the complete records off the front of ``buf`` (in place).

    Returns ``(kind, topic, data, stamp)`` for each; an incomplete record stays in ``buf``.
    """
    out, pos = [], 0
    while len(buf) - pos >= HEADER.size:
        kind, n_topic, n_data, stamp = HEADER.unpack_from(buf, pos)
        end = pos + HEADER.size + n_topic + n_data
        if end > len(buf):
            break
        start = pos + HEADER.size
        out.append((kind, bytes(buf[start:start + n_topic]).decode(),
                    bytes(buf[start + n_topic:end]), stamp))
        pos = end
    del buf[:pos]
    return out


class FeedWriter:
    """Writes records to the bridge's stdin (file descriptor ``fd``), batched after each SOI.

    ``defer(fn)`` calls the batch's write ``fn`` now or later (default: now).
    """

    def __init__(self, fd: int, defer=None):
        self.fd = fd
        self.defer = defer or (lambda fn: fn())
        os.set_blocking(fd, False)
        try:
            fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, PIPE_SIZE)
        except (AttributeError, OSError):
            pass  # the default capacity (64 kB) then
        self.batch: list[tuple[str, bytes, int]] = []
        self.announced: list[bytes] = []
        self.waiting = bytearray()
        self.after_soi = False
        self.last_flush = time.time_ns()
        self.closed = False
        self.sent = self.dropped = 0

    def announce(self, topic: str, msgtype: str) -> None:
        """Tell the bridge about ``topic`` (its channel is advertised with the next batch)."""
        self.announced.append(record(ANNOUNCE, topic, msgtype.encode()))

    def put(self, topic: str, data: bytes) -> None:
        """Queue one message; write the batch if an SOI command came before it (or it is late)."""
        now = time.time_ns()
        if self.after_soi or now - self.last_flush > FLUSH_MAX * 1e9:
            self.last_flush, self.after_soi = now, False
            self.defer(self.flush)
        self.batch.append((topic, data, now))
        self.after_soi = topic.endswith(SOI_SUFFIX)

    def flush(self) -> None:
        """Write what is queued, as far as the pipe takes it without blocking."""
        self.last_flush = time.time_ns()
        self.after_soi = False
        if self.closed:
            self.batch.clear()
            return
        self.waiting += b"".join(self.announced)
        self.announced.clear()
        if len(self.waiting) > BUFFER_MAX:
            self.dropped += len(self.batch)
        else:
            self.sent += len(self.batch)
            self.waiting += b"".join(record(MESSAGE, topic, data, stamp)
                                     for topic, data, stamp in self.batch)
        self.batch.clear()
        if not self.waiting:
            return
        try:
            n = os.write(self.fd, self.waiting)
        except BlockingIOError:
            return
        except OSError:  # the bridge has gone (EPIPE): stop feeding it
            self.closed = True
            self.waiting.clear()
            return
        del self.waiting[:n]


SEND_SHARE = 0.5
"""Share of the interval between two SOI commands, counted from an SOI command, in which the
bridge sends what it read (:class:`SendPacer`): at 1500 rpm, one cylinder, the first 40 ms of
the 80-ms cycle, while the next IVC comes 80 ms after the last one and its SOI window takes
about 1 ms. A bridge at SCHED_IDLE on a loaded machine may get the CPU at any moment; what it
has not sent by then waits for the next SOI command's batch instead of going out (and being
decoded by the viewer, at the viewer's priority) while the next window may be open."""

PACER_HISTORY = 8
"""SOI intervals the pacer takes the median of."""

KEEP_INTERVALS = 2
"""SOI intervals of messages, before the latest SOI command, that a bridge which has fallen
behind still sends (:meth:`SendPacer.keep_from`); older ones are dropped and counted."""


class SendPacer:
    """When the bridge may send: inside :data:`SEND_SHARE` of the SOI interval after an SOI.

    :meth:`soi` books each SOI command's stamp (ns, the recorder's wall clock at receipt, the
    clock of :func:`time.time_ns`); the interval is the median of the last
    :data:`PACER_HISTORY` differences between them (the firing interval with several
    cylinders). Before the second SOI command, and once no SOI command has come for
    :data:`FLUSH_MAX` s beyond an interval (a graph with no driving controller, the end of a
    run), it always may.

    >>> p = SendPacer()
    >>> for k in range(3):
    ...     p.soi(k * 80_000_000)
    >>> [p.may_send(t * 1_000_000) for t in (161, 199, 201, 239)]
    [True, True, False, False]
    >>> p.may_send(160_000_000 + int((0.08 + FLUSH_MAX) * 1e9) + 1)
    True
    """

    def __init__(self, share: float = SEND_SHARE, history: int = PACER_HISTORY):
        self.share = share
        self.last: int | None = None
        self.intervals: deque[int] = deque(maxlen=history)

    def soi(self, stamp: int) -> None:
        """Book an SOI command received (by the recorder) at ``stamp`` ns."""
        if self.last is not None:
            if stamp <= self.last:
                return
            self.intervals.append(stamp - self.last)
        self.last = stamp

    def keep_from(self) -> float:
        """Return the oldest stamp (ns) still worth sending (-inf before two SOI commands).

        That is :data:`KEEP_INTERVALS` intervals before the latest SOI command. A bridge that
        fell further behind (starved of CPU) sends only the latest cycles, not a burst of old
        ones that its viewer would decode at once.

        >>> p = SendPacer()
        >>> for stamp in (0, 80, 160):
        ...     p.soi(stamp)
        >>> p.keep_from()
        0.0
        """
        if self.last is None or not self.intervals:
            return -math.inf
        return self.last - KEEP_INTERVALS * statistics.median(self.intervals)

    def may_send(self, now: int | None = None) -> bool:
        """Whether ``now`` (ns, default :func:`time.time_ns`) is inside the send window."""
        if self.last is None or not self.intervals:
            return True
        now = time.time_ns() if now is None else now
        interval = statistics.median(self.intervals)
        if now - self.last > interval + FLUSH_MAX * 1e9:
            return True  # the SOI commands have stopped: nothing to keep clear of
        return now - self.last <= self.share * interval
