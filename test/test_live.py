"""The Foxglove WebSocket server (``dualfuel run --live``, ``dualfuel live``) with a real client.

The client is ``websockets`` speaking the Foxglove WebSocket protocol (foxglove/ws-protocol
docs/spec.md; subprotocol ``foxglove.sdk.v1`` of foxglove-sdk's server): JSON control messages,
binary message data (opcode 1, uint32 subscription id, uint64 timestamp, payload). Float64
payloads are CDR: a 4-byte encapsulation header, then the little-endian double.
"""

import asyncio
import contextlib
import json
import math
import struct
import threading
import time

import pytest
from graph_helpers import start, stop, write_case
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from dualfuel_ros.nodes import topics as T
from dualfuel_ros.ros import live
from dualfuel_ros.ros.bag import read_bag

pytestmark = pytest.mark.graph

websockets = pytest.importorskip("websockets")

SUBPROTOCOL = "foxglove.sdk.v1"


def test_schemas_and_plot_message():
    """ros2msg schemas carry the dependencies; the p-theta message reads its grid from the label."""
    diag = live.ros2msg_schema("diagnostic_msgs/msg/DiagnosticArray")
    assert diag.encoding == "ros2msg" and diag.name == "diagnostic_msgs/msg/DiagnosticArray"
    text = diag.data.decode()
    assert "MSG: diagnostic_msgs/DiagnosticStatus" in text and "MSG: std_msgs/Header" in text
    assert live.ros2msg_schema("no_such_pkg/msg/Nothing") is None
    msg = Float64MultiArray(data=[1.0, 2.0, 5.0, 4.0, float("nan")])
    msg.layout.dim = [MultiArrayDimension(label="crank_angle: linspace(-2, 2, 5) CAD aTDC; bar",
                                          size=5, stride=5)]
    out = live.pressure_plot(msg, 7)
    assert out["crank_angle"] == [-2.0, -1.0, 0.0, 1.0, 2.0]
    assert out["pressure"] == [1.0, 2.0, 5.0, 4.0, None]  # JSON has no NaN
    assert (out["p_max"], out["theta_p_max"], out["cycle"]) == (5.0, 0.0, 7)
    # decimated for the view: every 2nd of 5 samples; the peak from every sample
    msg.data = [1.0, 6.0, 5.0, 4.0, 3.0]
    out = live.pressure_plot(msg, 0, points=3)
    assert out["crank_angle"] == [-2.0, 0.0, 2.0] and out["pressure"] == [1.0, 5.0, 3.0]
    assert (out["p_max"], out["theta_p_max"]) == (6.0, -1.0)
    assert live.pressure_plot(Float64MultiArray(), 0) is None
    assert live.in_graph("/rig2/engine/ca50", "rig2") and not live.in_graph("/engine/ca50", "rig2")
    assert live.in_graph("/engine/ca50", "")


class Client:
    """A Foxglove WebSocket client: channels by topic, decoded messages by topic."""

    def __init__(self, ws):
        self.ws, self.info, self.channels, self.subs = ws, None, {}, {}
        self.values: dict[str, list] = {}
        self.stamps: dict[str, list] = {}  # each message's log time, ns
        self.params: list[dict] = []
        self.status: list[dict] = []

    async def pump(self, until, timeout):
        """Read messages until ``until()`` is true; False on timeout or a closed connection."""
        deadline = time.monotonic() + timeout
        while not until():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                raw = await asyncio.wait_for(self.ws.recv(), min(left, 1.0))
            except asyncio.TimeoutError:
                continue
            except websockets.ConnectionClosed:
                return until()
            self.handle(raw)
        return True

    def handle(self, raw):
        if isinstance(raw, str):
            doc = json.loads(raw)
            if doc["op"] == "serverInfo":
                self.info = doc
            elif doc["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in doc["channels"]})
            elif doc["op"] == "parameterValues":
                self.params.append(doc)
            elif doc["op"] == "status":
                self.status.append(doc)
            return
        assert raw[0] == 1, f"unexpected binary opcode {raw[0]}"
        sub_id, stamp = struct.unpack_from("<IQ", raw, 1)
        channel = self.subs[sub_id]
        self.stamps.setdefault(channel["topic"], []).append(stamp)
        payload = raw[13:]
        if channel["encoding"] == "json":
            value = json.loads(payload)
        elif channel["schemaName"] == "std_msgs/msg/Float64":
            value = struct.unpack_from("<d", payload, 4)[0]
        else:
            value = payload
        self.values.setdefault(channel["topic"], []).append(value)

    async def subscribe(self, *topics):
        subs = []
        for topic in topics:
            sub_id = len(self.subs) + 1
            self.subs[sub_id] = self.channels[topic]
            subs.append({"id": sub_id, "channelId": self.channels[topic]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))


async def connect(port, subprotocols=(SUBPROTOCOL,), **kwargs):
    deadline = time.monotonic() + 60
    while True:
        try:
            return await websockets.connect(f"ws://127.0.0.1:{port}",
                                            subprotocols=list(subprotocols), max_size=None,
                                            **kwargs)
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.1)


def _late_publisher(stop_event):
    """A node started while the graph runs, publishing a topic the graph does not have."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import Float64
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("late_controller", context=ctx)
    pub = node.create_publisher(Float64, "/control/late/soi", 10)
    while not stop_event.wait(0.1):
        pub.publish(Float64(data=-12.5))
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


async def session(port, late_started):
    """Everything a user's client does during the run; returns the client's observations."""
    client = Client(await connect(port))
    # a slow reader: subscribes to every channel and never reads (its TCP window fills); no
    # keepalive pings of its own (unread, their pongs would close it from its side after 40 s)
    slow = Client(await connect(port, max_queue=1, ping_interval=None))
    want = {"/engine/ca50", "/control/ca50_ref", "/engine/cylinder_pressure/plot", "/diagnostics"}
    assert await client.pump(lambda: want <= set(client.channels), 90), sorted(client.channels)
    assert "parameters" in client.info["capabilities"]
    late_started.set()  # a node that appears now: its topic must be advertised when it appears
    await slow.pump(lambda: "/engine/ca50" in slow.channels, 30)
    # a client of the ws-protocol spec's older subprotocol name (Foxglove Studio 1.x)
    old = Client(await connect(port, subprotocols=["foxglove.websocket.v1"]))
    assert old.ws.subprotocol == "foxglove.websocket.v1"
    assert client.ws.subprotocol == SUBPROTOCOL
    assert await old.pump(lambda: "/engine/ca50" in old.channels, 30)
    await old.subscribe("/engine/ca50")
    assert await old.pump(lambda: len(old.values.get("/engine/ca50", [])) >= 3, 60)
    await old.ws.close()
    await slow.subscribe(*slow.channels)
    await client.subscribe(*sorted(want))
    assert await client.pump(lambda: len(client.values.get("/control/ca50_ref", [])) >= 5, 60)
    before = list(client.values["/control/ca50_ref"])
    # a client that misbehaves: bad JSON, an unknown op, an unknown channel, binary garbage
    bad = Client(await connect(port))
    for junk in ("{not json", json.dumps({"op": "fly"}),
                 json.dumps({"op": "subscribe", "subscriptions": [{"id": 9, "channelId": 99999}]}),
                 b"\x07garbage"):
        try:
            await bad.ws.send(junk)
        except websockets.ConnectionClosed:
            break
    await bad.pump(lambda: False, 3)
    assert any("Unknown channel" in s["message"] or "Invalid" in s["message"]
               for s in bad.status), bad.status
    await bad.ws.close()
    # a write out of range is refused, a valid one changes the reference from the next cycle
    await client.ws.send(json.dumps({"op": "setParameters", "id": "bad", "parameters": [
        {"name": "CA50_ref_offset", "value": 9.0}]}))
    await client.ws.send(json.dumps({"op": "setParameters", "id": "ok", "parameters": [
        {"name": "CA50_ref_offset", "value": 2.0}]}))
    n0 = len(client.values["/control/ca50_ref"])
    assert await client.pump(lambda: len(client.values["/control/ca50_ref"]) >= n0 + 5, 30)
    assert await client.pump(lambda: "/control/late/soi" in client.channels, 60)
    await client.subscribe("/control/late/soi")
    assert await client.pump(lambda: "/control/late/soi" in client.values, 30)
    await client.pump(lambda: False, 600)  # until the run ends and the server closes
    return client, before


def _ca50_refs(bag):
    data = read_bag(bag, {"/engine/ca50", "/control/ca50_ref", "/diagnostics"})
    return ([m.data for _, m in data["/engine/ca50"]],
            [m.data for _, m in data["/control/ca50_ref"]], data["/diagnostics"])


def test_live_client_during_realtime_run(tmp_path):
    """A client watches a real-time run, steers its reference and misbehaves; the run is intact."""
    case = write_case(tmp_path / "live_case.yaml", duration=12.0, change_at=4.0,
                      change={"ca50_ref": 8.0}, controllers=["adaptive"], shadow=False)
    out = tmp_path / "out"
    proc = start(["dualfuel", "run", str(case), "--realtime", "--live", "0", "--out", str(out)])
    port = None
    for line in proc.stdout:
        if "Foxglove server at ws://" in line:
            port = int(line.split("ws://")[1].split()[0].rsplit(":", 1)[1])
            break
    assert port, f"no server line from dualfuel run (status {proc.poll()})"
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    late_started, stop_late = threading.Event(), threading.Event()
    late = threading.Thread(target=lambda: late_started.wait(120) and _late_publisher(stop_late),
                            daemon=True)
    late.start()
    try:
        client, before = asyncio.run(session(port, late_started))
        proc.wait(timeout=300)  # the run ends by itself
    finally:
        late_started.set()
        stop_late.set()
        code, _ = stop(proc, timeout=60)
        reader.join(5)
    assert code == 0, "".join(lines[-20:])
    ca50_bag, ref_bag, diagnostics = _ca50_refs(out / "bag" / "adaptive")
    got = [v for v in client.values["/engine/ca50"] if math.isfinite(v)]
    assert len(got) >= 10
    assert all(v in ca50_bag for v in got)              # bit-exact: the CDR is forwarded
    refs = client.values["/control/ca50_ref"]
    assert all(v in ref_bag for v in refs)
    assert set(before) == {8.0} and refs[-1] == 10.0  # 8 CAD + the 2-CAD offset
    assert ref_bag[0] == 8.0 and ref_bag[-1] == 10.0
    # the refused write: a status to the client, the value unchanged
    assert any("out of range" in s["message"] for s in client.status)
    answer = {p["id"]: p["parameters"] for p in client.params if p.get("id")}
    assert answer["bad"][0]["value"] == 0.0 and answer["ok"][0]["value"] == 2.0
    plots = client.values["/engine/cylinder_pressure/plot"]
    assert plots and len(plots[-1]["crank_angle"]) == len(plots[-1]["pressure"]) > 100
    assert client.values["/control/late/soi"][:1] == [-12.5]
    text = " ".join(kv.value + " " + s.message for _, m in diagnostics for s in m.status
                    for kv in s.values)
    assert "CA50_ref_offset" in text  # the calibration change is logged on /diagnostics


def test_layout_file_is_current_and_reads_graph_channels():
    """config/foxglove/dualfuel.json is what foxglove_layout generates; its panels read channels
    the server advertises for a default-namespace graph."""
    from dualfuel_ros.ros import foxglove_layout
    assert foxglove_layout.LAYOUT_FILE.read_text() == foxglove_layout.layout_text(), \
        "run: python -m dualfuel_ros.ros.foxglove_layout"
    doc = json.loads(foxglove_layout.LAYOUT_FILE.read_text())
    graph = {T.resolve(t) for t in T.graph_types(1)}
    plots = {T.resolve(t) + live.PLOT_SUFFIX for t in live.PRESSURE_TOPICS}
    read = foxglove_layout.referenced_topics(doc)
    assert read <= graph | plots, sorted(read - graph - plots)
    assert {"/engine/ca50", "/control/ca50_ref", "/engine/egr_estimate", "/engine/egr",
            "/engine/cylinder_pressure/plot", "/diagnostics"} <= read
    panels = {key.split("!")[0] for key in doc["configById"]}
    assert {"Plot", "DiagnosticSummary", "Parameters"} <= panels


def test_port_in_use_is_one_line_and_status_2():
    """A port another program holds: one clear line and exit status 2, no traceback."""
    import socket
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        port = sock.getsockname()[1]
        proc = start(["dualfuel", "live", "--port", str(port), "--duration", "5"])
        code, out = proc.wait(120), proc.stdout.read()
    assert code == 2, out
    assert "cannot serve on 127.0.0.1" in out and "Traceback" not in out


@contextlib.contextmanager
def ecu_and_bridge(publish_ca50=True):
    """An ECU-like node (``/engine/ca50`` every 2nd spin if ``publish_ca50``, and an
    ``/engine/soi_cmd`` publisher) and a LiveBridge, spun in a thread of this process."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float64
    ctx = Context()
    rclpy.init(context=ctx)
    stop_event = threading.Event()
    bridge = spinner = executor = None
    try:
        ecu = rclpy.create_node("ecu_like", context=ctx)
        pub = ecu.create_publisher(Float64, "/engine/ca50", 10)
        soi = ecu.create_publisher(Float64, "/engine/soi_cmd", 10)
        bridge = live.LiveBridge("", port=0, context=ctx)
        executor = EventsExecutor(context=ctx)
        executor.add_node(ecu)
        executor.add_node(bridge)

        def spin():
            n = 0
            while not stop_event.is_set():
                executor.spin_once(timeout_sec=0.02)
                n += 1
                if publish_ca50 and n % 2 == 0:
                    pub.publish(Float64(data=float(n)))

        spinner = threading.Thread(target=spin, daemon=True)
        spinner.start()
        assert wait_for(lambda: {"/engine/ca50", "/engine/soi_cmd"} <= set(bridge.channels))
        yield bridge, pub, soi
    finally:
        stop_event.set()
        if spinner is not None:
            spinner.join(10)
        if bridge is not None:
            bridge.close()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=ctx)


def wait_for(cond, timeout=30):
    deadline = time.monotonic() + timeout
    while not cond() and time.monotonic() < deadline:
        time.sleep(0.05)
    return cond()


def test_dds_reader_only_while_a_client_subscribes():
    """No client: the graph's writer has no extra reader. A subscribed client adds one (shared by
    a second, stalled client, which does not hold up the first); it goes when both leave."""
    with ecu_and_bridge() as (bridge, pub, soi):
        time.sleep(1.0)  # several discovery and flush periods
        assert pub.get_subscription_count() == 0 and "/engine/ca50" not in bridge.subs
        assert soi.get_subscription_count() == 0  # no client: not even the SOI trigger

        async def clients():
            first = Client(await connect(bridge.port))
            assert await first.pump(lambda: "/engine/ca50" in first.channels, 30)
            await first.subscribe("/engine/ca50")
            assert await first.pump(lambda: len(first.values.get("/engine/ca50", [])) >= 3, 30)
            assert pub.get_subscription_count() == 1
            assert soi.get_subscription_count() == 1  # the trigger of the forwarding
            stalled = Client(await connect(bridge.port, max_queue=1, ping_interval=None))
            assert await stalled.pump(lambda: "/engine/ca50" in stalled.channels, 30)
            await stalled.subscribe("/engine/ca50")  # and never reads again
            n0 = len(first.values["/engine/ca50"])
            assert await first.pump(lambda: len(first.values["/engine/ca50"]) >= n0 + 20, 60)
            assert pub.get_subscription_count() == 1
            await first.ws.close()
            stalled.ws.transport.abort()  # a client that vanishes without a close handshake

        asyncio.run(clients())
        assert wait_for(lambda: pub.get_subscription_count() == soi.get_subscription_count() == 0)
        assert "/engine/ca50" not in bridge.subs


def test_forwarded_after_the_soi_command(monkeypatch):
    """What the bridge receives waits in its DDS reader until the next SOI command, then goes
    out in order with the publishers' timestamps; without SOIs it goes out every HOLD_MAX s."""
    from std_msgs.msg import Float64
    monkeypatch.setattr(live, "HOLD_MAX", 1e9)  # no SOI-less forwarding until told
    with ecu_and_bridge(publish_ca50=False) as (bridge, pub, soi):
        async def client_session():
            c = Client(await connect(bridge.port))
            assert await c.pump(lambda: "/engine/soi_cmd" in c.channels, 30)
            await c.subscribe("/engine/ca50", "/engine/soi_cmd")
            assert wait_for(lambda: pub.get_subscription_count() == 1
                            and soi.get_subscription_count() == 1)
            sent = []
            for k in range(5):
                sent.append(time.time_ns())
                pub.publish(Float64(data=float(k)))
            await c.pump(lambda: False, 1.5)  # several flush periods: nothing may come
            assert "/engine/ca50" not in c.values and bridge.forwarded == 0
            t_soi = time.time_ns()
            soi.publish(Float64(data=-12.5))
            assert await c.pump(lambda: len(c.values.get("/engine/ca50", [])) == 5, 30)
            assert c.values["/engine/ca50"] == [0.0, 1.0, 2.0, 3.0, 4.0]
            assert c.values["/engine/soi_cmd"] == [-12.5]
            stamps = c.stamps["/engine/ca50"]
            assert stamps == sorted(stamps) and sent[0] - 10**9 < stamps[0]
            assert stamps[-1] < t_soi  # the publisher's time, not the moment of forwarding
            monkeypatch.setattr(live, "HOLD_MAX", 0.0)  # now: forward without an SOI
            pub.publish(Float64(data=7.0))
            assert await c.pump(lambda: c.values["/engine/ca50"][-1:] == [7.0], 30)
            await c.ws.close()

        asyncio.run(client_session())


def _spin_and_read_feed(executor, bridge, r, stop_event) -> list:
    """Start the executor's spin and the bridge's feed reader (pipe end ``r``) as threads."""
    def spin():
        while not stop_event.is_set():
            executor.spin_once(timeout_sec=0.02)

    threads = [threading.Thread(target=spin, daemon=True),
               threading.Thread(target=bridge.read_feed, args=(r,), daemon=True)]
    for t in threads:
        t.start()
    return threads


def test_fed_by_the_recorder_without_a_reader_of_its_own(tmp_path, monkeypatch):
    """``run --live``'s bridge (source stdin) is fed by the run's recorder after each SOI command:
    with a client subscribed the graph's writers still have the recorder as their only reader,
    and the client gets the bag's bytes in order once the SOI command has been sent."""
    import os

    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float64

    from dualfuel_ros.ros import feed
    from dualfuel_ros.ros.bag import BagRecorder
    monkeypatch.setattr(feed, "FLUSH_MAX", 1e9)  # only an SOI command sends a batch
    r, w = os.pipe()
    monkeypatch.setattr(feed, "ACTIVE", feed.FeedWriter(w))
    ctx = Context()
    rclpy.init(context=ctx)
    stop_event = threading.Event()
    threads, recorder, bridge, executor = [], None, None, None
    try:
        ecu = rclpy.create_node("ecu_like", context=ctx)
        pub = ecu.create_publisher(Float64, "/engine/ca50", 10)
        soi = ecu.create_publisher(Float64, "/engine/soi_cmd", 10)
        recorder = BagRecorder(tmp_path / "bag", context=ctx)
        bridge = live.LiveBridge("", port=0, source="stdin", context=ctx)
        executor = EventsExecutor(context=ctx)
        for node in (ecu, recorder, bridge):
            executor.add_node(node)

        threads = _spin_and_read_feed(executor, bridge, r, stop_event)
        assert wait_for(lambda: {"/engine/ca50", "/engine/soi_cmd"} <= set(recorder.subs))
        assert wait_for(lambda: pub.get_subscription_count() == 1)
        soi.publish(Float64(data=0.0))  # the first batch (the announcements) goes out
        assert wait_for(lambda: recorder.counts.get("/engine/soi_cmd") == 1)
        pub.publish(Float64(data=-1.0))  # with the first message after the SOI command
        assert wait_for(lambda: {"/engine/ca50", "/engine/soi_cmd"} <= set(bridge.channels))

        async def client_session():
            c = Client(await connect(bridge.port))
            assert await c.pump(lambda: "/engine/soi_cmd" in c.channels, 30)
            await c.subscribe("/engine/ca50", "/engine/soi_cmd")
            await c.pump(lambda: False, 0.5)  # the subscription reaches the executor
            for k in range(5):
                pub.publish(Float64(data=float(k)))
            await c.pump(lambda: False, 1.0)
            assert "/engine/ca50" not in c.values  # in the IVC -> SOI window: nothing yet
            assert pub.get_subscription_count() == 1 and not bridge.subs  # the recorder only
            soi.publish(Float64(data=-12.5))
            pub.publish(Float64(data=5.0))  # a message after the SOI command sends the batch
            assert await c.pump(lambda: "/engine/soi_cmd" in c.values, 30)
            assert c.values["/engine/ca50"] == [-1.0, 0.0, 1.0, 2.0, 3.0, 4.0]  # to the SOI
            assert c.values["/engine/soi_cmd"] == [-12.5]
            stamps = c.stamps["/engine/ca50"]
            assert stamps == sorted(stamps) and stamps[-1] <= c.stamps["/engine/soi_cmd"][0]
            await c.ws.close()

        asyncio.run(client_session())
        assert pub.get_subscription_count() == 1
    finally:
        stop_event.set()
        os.close(w)  # the end of the feed: read_feed returns
        for t in threads:
            t.join(10)
        os.close(r)
        if recorder is not None:
            recorder.close()
        if bridge is not None:
            bridge.close()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=ctx)
    data = read_bag(tmp_path / "bag", {"/engine/ca50"})
    assert [m.data for _, m in data["/engine/ca50"]] == [-1.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def test_the_feed_is_sent_only_in_the_send_window_after_an_soi(tmp_path):
    """``run --live``'s bridge sends what it read only in the first half of the SOI interval
    (feed.SendPacer): a batch read too long after its SOI command waits, in order, for the
    next batch, so a bridge that got the CPU late sends nothing while the next cycle's IVC ->
    SOI window may be open."""
    import os

    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from dualfuel_ros.ros import feed

    def float64(v):
        return b"\x00\x01\x00\x00" + struct.pack("<d", v)

    ms = 1_000_000
    r, w = os.pipe()
    ctx = Context()
    rclpy.init(context=ctx)
    stop_event = threading.Event()
    threads, bridge, executor = [], None, None
    try:
        bridge = live.LiveBridge("", port=0, source="stdin", context=ctx)
        executor = EventsExecutor(context=ctx)
        executor.add_node(bridge)

        threads = _spin_and_read_feed(executor, bridge, r, stop_event)
        os.write(w, feed.record(feed.ANNOUNCE, "/engine/ca50", b"std_msgs/msg/Float64")
                 + feed.record(feed.ANNOUNCE, "/engine/soi_cmd", b"std_msgs/msg/Float64"))

        async def client_session():
            c = Client(await connect(bridge.port))
            assert await c.pump(lambda: "/engine/soi_cmd" in c.channels, 30)
            await c.subscribe("/engine/ca50", "/engine/soi_cmd")
            await c.pump(lambda: False, 0.5)  # the subscription reaches the executor
            now = time.time_ns()  # SOIs 100 ms apart, the last 200 ms ago: past its window
            os.write(w, feed.record(feed.MESSAGE, "/engine/soi_cmd", float64(-1.0), now - 300 * ms)
                     + feed.record(feed.MESSAGE, "/engine/soi_cmd", float64(-2.0), now - 200 * ms)
                     + feed.record(feed.MESSAGE, "/engine/ca50", float64(1.0), now - 199 * ms))
            await c.pump(lambda: False, 1.0)
            assert not c.values  # held: read outside the window
            now = time.time_ns()  # the next SOI: everything goes out after it, in order
            os.write(w, feed.record(feed.MESSAGE, "/engine/soi_cmd", float64(-3.0), now)
                     + feed.record(feed.MESSAGE, "/engine/ca50", float64(2.0), now + ms))
            assert await c.pump(lambda: len(c.values.get("/engine/ca50", [])) == 2, 30)
            # -1.0 lies exactly KEEP_INTERVALS intervals before -3.0 (two intervals: their
            # median is their mean), the catch-up rule's border, where float rounding of ns
            # stamps decides; what the window held (-2.0, 1.0) goes out, in order, after -3.0
            assert c.values["/engine/soi_cmd"][-2:] == [-2.0, -3.0]
            assert c.values["/engine/soi_cmd"][:-2] in ([], [-1.0])
            assert c.values["/engine/ca50"] == [1.0, 2.0]
            await c.ws.close()

        asyncio.run(client_session())
    finally:
        stop_event.set()
        os.close(w)
        for t in threads:
            t.join(10)
        os.close(r)
        if bridge is not None:
            bridge.close()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=ctx)
