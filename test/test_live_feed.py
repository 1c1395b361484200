"""The recorder -> bridge feed of ``dualfuel run --live`` (dualfuel_ros/ros/feed.py), no DDS."""

import os

import pytest

from dualfuel_ros.ros import feed

pytestmark = pytest.mark.unit


def _readable(fd):
    import select
    return bool(select.select([fd], [], [], 0)[0])


def test_batch_written_only_after_the_soi_command():
    """Messages wait in memory until the first message after an SOI command.

    Then one write holds the announcements and every message in order, the SOI last, CDR bytes
    unchanged; the message that triggered it goes with the next batch.
    """
    r, w = os.pipe()
    try:
        writer = feed.FeedWriter(w)
        writer.announce("/engine/ca50", "std_msgs/msg/Float64")
        writer.put("/engine/ca50", b"\x00\x01\x00\x00" + bytes(8))
        writer.put("/cyl2/engine/ivc_data", b"abc")
        assert not _readable(r)  # inside the IVC -> SOI window: nothing for the bridge yet
        writer.put("/cyl2/engine/soi_cmd", b"soi")
        assert not _readable(r)  # the plant may not have had the SOI command yet
        writer.put("/engine/cylinder_pressure", b"after")
        assert _readable(r)
        buf = bytearray(os.read(r, 1 << 20))
        records = feed.parse(buf)
        assert not buf
        assert [(k, t, d) for k, t, d, _ in records] == [
            (feed.ANNOUNCE, "/engine/ca50", b"std_msgs/msg/Float64"),
            (feed.MESSAGE, "/engine/ca50", b"\x00\x01\x00\x00" + bytes(8)),
            (feed.MESSAGE, "/cyl2/engine/ivc_data", b"abc"),
            (feed.MESSAGE, "/cyl2/engine/soi_cmd", b"soi")]
        stamps = [s for k, _, _, s in records if k == feed.MESSAGE]
        assert stamps == sorted(stamps) and stamps[0] > 0
        assert writer.sent == 3 and writer.dropped == 0
    finally:
        os.close(r)
        os.close(w)


def test_partial_record_stays_until_complete():
    """parse() takes only complete records off the front of the buffer."""
    data = feed.record(feed.MESSAGE, "/a", b"xyz", 5) + feed.record(feed.MESSAGE, "/b", b"12", 6)
    buf = bytearray(data[:-1])
    assert [t for _, t, _, _ in feed.parse(buf)] == ["/a"]
    buf += data[-1:]
    assert feed.parse(buf) == [(feed.MESSAGE, "/b", b"12", 6)] and not buf


def test_a_bridge_that_does_not_read_never_blocks_the_recorder(monkeypatch):
    """The pipe full, the writer returns at once.

    Beyond BUFFER_MAX a batch's messages are dropped and counted, announcements never; what
    waits goes out in order once read.
    """
    monkeypatch.setattr(feed, "BUFFER_MAX", 200_000)
    r, w = os.pipe()
    try:
        writer = feed.FeedWriter(w)
        payload = bytes(10_000)
        for k in range(400):  # 4 MB: far beyond the pipe and BUFFER_MAX
            writer.put("/engine/cylinder_pressure", payload)
            writer.put("/engine/soi_cmd", k.to_bytes(4, "little"))
        writer.announce("/late/topic", "std_msgs/msg/Float64")
        writer.flush()
        assert writer.dropped > 0 and writer.sent + writer.dropped == 800
        got, buf = [], bytearray()
        while _readable(r) or writer.waiting:
            buf += os.read(r, 1 << 20)
            got += feed.parse(buf)
            writer.flush()
        assert not buf
        sois = [int.from_bytes(d, "little") for k, t, d, _ in got if t == "/engine/soi_cmd"]
        assert sois == sorted(sois) and len(sois) * 2 == writer.sent
        assert got[-1][:2] == (feed.ANNOUNCE, "/late/topic")
    finally:
        os.close(r)
        os.close(w)


def test_a_bridge_that_has_gone_stops_the_feed():
    """The bridge's end closed (EPIPE): the writer stops, without an exception to the recorder."""
    r, w = os.pipe()
    os.close(r)
    writer = feed.FeedWriter(w)
    writer.put("/engine/soi_cmd", b"x")
    writer.put("/engine/ca50", b"y")
    assert writer.closed
    writer.put("/engine/soi_cmd", b"z")
    writer.flush()
    assert not writer.batch
    os.close(w)


def test_the_write_waits_for_defer():
    """With ``defer`` (run --live: AfterSoi.run) the batch's write happens when defer runs it."""
    r, w = os.pipe()
    held = []
    try:
        writer = feed.FeedWriter(w, defer=held.append)
        writer.put("/engine/soi_cmd", b"soi")
        writer.put("/engine/ca50", b"after")
        assert len(held) == 1 and not _readable(r)  # the plant has not booked the SOI yet
        held.pop()()
        assert [t for _, t, _, _ in feed.parse(bytearray(os.read(r, 1 << 20)))] == [
            "/engine/soi_cmd", "/engine/ca50"]  # what is queued when it runs
    finally:
        os.close(r)
        os.close(w)


def test_the_pacer_sends_only_in_the_first_part_of_the_soi_interval():
    """SendPacer: the window is SEND_SHARE of the median SOI interval after the latest SOI.

    Six cylinders' SOIs 13.3 ms apart, one stamp out of order (a second controller's topic
    read later) ignored; before two SOIs, and once they have stopped, it always may send.
    """
    ms = 1_000_000
    pacer = feed.SendPacer(share=0.5)
    assert pacer.may_send(0)
    pacer.soi(1000 * ms)
    assert pacer.may_send(5000 * ms)  # one SOI: no interval known yet
    for k in range(1, 7):
        pacer.soi(int((1000 + 13.3 * k) * ms))
    pacer.soi(1010 * ms)  # older than the latest: not an interval
    last = int((1000 + 13.3 * 6) * ms)
    assert pacer.last == last
    assert pacer.may_send(last + 6 * ms) and not pacer.may_send(last + 7 * ms)
    assert not pacer.may_send(last + int(13.3 * ms))  # the next window may be open
    assert pacer.may_send(last + int((0.0133 + feed.FLUSH_MAX) * 1e9) + ms)  # SOIs stopped


def test_a_bridge_behind_keeps_only_the_latest_intervals():
    """keep_from: KEEP_INTERVALS SOI intervals before the latest SOI; nothing dropped before
    two SOIs are known."""
    pacer = feed.SendPacer()
    assert pacer.keep_from() == float("-inf")
    for k in range(10):
        pacer.soi(k * 80)
    assert pacer.keep_from() == 720 - feed.KEEP_INTERVALS * 80
