"""The XCP slave: the protocol on raw packets, on TCP (one master, fuzzing) and with pyxcp."""

import random
import socket
import struct
import time

import pytest

from dualfuel_ros.mcd import a2l
from dualfuel_ros.mcd.xcp import CMD, ERRORS, ID_BASE, XcpSlave, XcpTcpServer, parse_address

ECU = a2l.ecu_map(1)
OFFSET = ECU.characteristic("CA50_ref_offset").address
CA50 = ECU.measurement("CA50_measured").address


def err(name):
    return bytes([0xFE, ERRORS[name]])


def connected(**kw):
    writes = []
    slave = XcpSlave(ECU, "ecu", "/somewhere/ecu.a2l", on_write=lambda n, v: writes.append((n, v)),
                     **kw)
    assert slave.handle(bytes([CMD["CONNECT"], 0]))[0] == 0xFF
    return slave, writes


def set_mta(slave, address):
    return slave.handle(bytes([CMD["SET_MTA"], 0, 0, 0]) + struct.pack("<I", address))


def download(slave, data):
    return slave.handle(bytes([CMD["DOWNLOAD"], len(data)]) + data)


@pytest.mark.unit
def test_connect_reports_intel_byte_granularity_and_sizes():
    slave = XcpSlave(ECU)
    assert slave.handle(bytes([CMD["GET_STATUS"]])) is None  # nothing before CONNECT
    r = slave.handle(bytes([CMD["CONNECT"], 0]))
    pid, resource, basic, max_cto, max_dto, proto, transport = struct.unpack("<BBBBHBB", r)
    assert pid == 0xFF and resource & 0x04 and resource & 0x01  # DAQ, CAL/PAG
    assert basic & 0x01 == 0 and basic & 0x06 == 0  # Intel, BYTE granularity
    assert basic & 0x80 and max_cto >= 16 and max_cto == a2l.MAX_CTO and max_dto == a2l.MAX_DTO
    assert slave.handle(bytes([CMD["SYNCH"]])) == err("ERR_CMD_SYNCH")
    assert slave.handle(bytes([CMD["GET_STATUS"]])) == b"\xff\x00\x00\x00\x00\x00"
    info = slave.handle(bytes([CMD["GET_COMM_MODE_INFO"]]))
    assert info[0] == 0xFF and info[2] & 0x01 and info[4] > 1  # master block mode
    assert slave.handle(bytes([CMD["DISCONNECT"]])) == b"\xff"
    assert slave.handle(bytes([CMD["GET_STATUS"]])) is None


@pytest.mark.unit
@pytest.mark.parametrize("kind, text", [(1, b"ecu"), (2, b"/somewhere/ecu.a2l")])
def test_get_id_gives_the_a2l_name_for_upload(kind, text):
    slave, _ = connected()
    r = slave.handle(bytes([CMD["GET_ID"], kind]))
    assert r[:2] == b"\xff\x00" and struct.unpack_from("<I", r, 4)[0] == len(text)
    assert slave.handle(bytes([CMD["UPLOAD"], len(text)])) == b"\xff" + text
    assert slave.mta == ID_BASE + len(text)


@pytest.mark.unit
def test_upload_short_upload_and_download_of_a_characteristic():
    slave, writes = connected()
    slave.set_measurement("CA50_measured", 7.25)
    r = slave.handle(bytes([CMD["SHORT_UPLOAD"], 8, 0, 0]) + struct.pack("<I", CA50))
    assert struct.unpack("<d", r[1:]) == (7.25,)
    assert set_mta(slave, OFFSET) == b"\xff"
    assert download(slave, struct.pack("<d", 2.0)) == b"\xff"
    assert writes == [("CA50_ref_offset", 2.0)] and slave.characteristic("CA50_ref_offset") == 2.0
    set_mta(slave, OFFSET)
    assert slave.handle(bytes([CMD["UPLOAD"], 8])) == b"\xff" + struct.pack("<d", 2.0)


@pytest.mark.unit
@pytest.mark.parametrize("address, value, code", [
    (OFFSET, 5.5, "ERR_OUT_OF_RANGE"),               # beyond the A2L limit 5 CAD
    (OFFSET, float("nan"), "ERR_OUT_OF_RANGE"),
    (CA50, 1.0, "ERR_ACCESS_DENIED"),                # a measurement: read only
    (0x00000000, 1.0, "ERR_ACCESS_DENIED"),          # nothing mapped
    (ECU.characteristics[-1].address + 4, 1.0, "ERR_ACCESS_DENIED"),  # past the last one
    (a2l.INFO_BASE, 1.0, "ERR_WRITE_PROTECTED"),     # the EPK
])
def test_refused_writes_change_nothing(address, value, code):
    slave, writes = connected()
    set_mta(slave, address)
    assert download(slave, struct.pack("<d", value)) == err(code)
    assert writes == [] and slave.characteristic("CA50_ref_offset") == 0.0


@pytest.mark.unit
def test_a_read_only_characteristic_is_write_protected(monkeypatch):
    import dataclasses

    from dualfuel_ros.control import characteristics as C
    ro = dataclasses.replace(C.CHARACTERISTICS["CA50_ref_offset"], writable=False)
    monkeypatch.setitem(C.CHARACTERISTICS, "CA50_ref_offset", ro)
    slave, writes = connected()
    set_mta(slave, OFFSET)
    assert download(slave, struct.pack("<d", 1.0)) == err("ERR_WRITE_PROTECTED") and not writes


@pytest.mark.unit
def test_errors_for_unknown_commands_bad_parameters_and_short_packets():
    slave, _ = connected()
    assert slave.handle(bytes([0xC0])) == err("ERR_CMD_UNKNOWN")
    assert slave.handle(bytes([CMD["SET_MTA"], 0])) == err("ERR_CMD_SYNTAX")
    assert slave.handle(bytes([CMD["UPLOAD"], 0])) == err("ERR_OUT_OF_RANGE")
    assert slave.handle(bytes([CMD["UPLOAD"], 255])) == err("ERR_OUT_OF_RANGE")
    assert slave.handle(bytes([CMD["SHORT_UPLOAD"], 8, 0, 0, 0, 0, 0, 0])) == \
        err("ERR_ACCESS_DENIED")
    assert slave.handle(bytes([CMD["SHORT_UPLOAD"], 8, 0, 1]) + struct.pack("<I", CA50)) == \
        err("ERR_OUT_OF_RANGE")  # address extension 1 does not exist
    assert slave.handle(bytes([CMD["DOWNLOAD_NEXT"], 8])) == err("ERR_SEQUENCE")
    assert slave.handle(bytes([CMD["ALLOC_ODT"], 0, 0, 0, 1])) == err("ERR_SEQUENCE")


@pytest.mark.unit
def test_block_mode_download_with_download_next():
    slave, writes = connected()
    set_mta(slave, OFFSET)
    big = a2l.MAX_CTO  # more than one DOWNLOAD packet holds: only with DOWNLOAD_NEXT
    assert slave.handle(bytes([CMD["DOWNLOAD"], big]) + bytes(a2l.MAX_CTO - 2)) is None
    assert slave.handle(bytes([CMD["DOWNLOAD_NEXT"], 1, 0])) == err("ERR_SEQUENCE") + b"\x02"
    # a write of 8 bytes split over DOWNLOAD + DOWNLOAD_NEXT, as a block master may send it
    set_mta(slave, OFFSET)
    value = struct.pack("<d", -3.0)
    slave.block = (OFFSET, bytearray(value[:3]), 5)
    assert slave.handle(bytes([CMD["DOWNLOAD_NEXT"], 5]) + value[3:]) == b"\xff"
    assert writes == [("CA50_ref_offset", -3.0)]


def daq_setup(slave, addresses, event=0, prescaler=1, timestamp=True):
    """Program one DAQ list of one ODT on ``addresses`` (8 bytes each); return its first PID."""
    ok = b"\xff"
    assert slave.handle(bytes([CMD["FREE_DAQ"]])) == ok
    assert slave.handle(bytes([CMD["ALLOC_DAQ"], 0, 1, 0])) == ok
    assert slave.handle(bytes([CMD["ALLOC_ODT"], 0, 0, 0, 1])) == ok
    assert slave.handle(bytes([CMD["ALLOC_ODT_ENTRY"], 0, 0, 0, 0, len(addresses)])) == ok
    assert slave.handle(bytes([CMD["SET_DAQ_PTR"], 0, 0, 0, 0, 0])) == ok
    for address in addresses:
        assert slave.handle(bytes([CMD["WRITE_DAQ"], 0xFF, 8, 0]) + struct.pack("<I", address)) \
            == ok
    mode = 0x10 if timestamp else 0
    assert slave.handle(bytes([CMD["SET_DAQ_LIST_MODE"], mode, 0, 0, event, 0, prescaler, 0])) \
        == ok
    r = slave.handle(bytes([CMD["START_STOP_DAQ_LIST"], 2, 0, 0]))
    assert r[0] == 0xFF
    assert slave.handle(bytes([CMD["START_STOP_SYNCH"], 1])) == ok
    return r[1]


@pytest.mark.unit
def test_daq_list_on_the_cycle_event_with_timestamps_and_prescaler():
    slave, _ = connected()
    pid = daq_setup(slave, [CA50, ECU.measurement("Speed").address], prescaler=2)
    info = slave.handle(bytes([CMD["GET_DAQ_PROCESSOR_INFO"]]))
    assert info[0] == 0xFF and info[1] & 0x01 and info[1] & 0x10  # dynamic, timestamps
    assert slave.handle(bytes([CMD["GET_STATUS"]]))[1] & 0x40  # DAQ running
    assert slave.handle(bytes([CMD["SET_DAQ_PTR"], 0, 0, 0, 0, 0])) == err("ERR_DAQ_ACTIVE")
    packets = []
    for k in range(4):
        slave.set_measurement("CA50_measured", 8.0 + k)
        slave.set_measurement("Speed", 1200.0)
        packets += slave.event(0, 100_000 * k)
        assert slave.event(1, 0) == []  # no list on another channel
    assert len(packets) == 2  # prescaler 2: cycles 0 and 2
    for p, k in zip(packets, (0, 2)):
        assert p[0] == pid and struct.unpack_from("<I", p, 1)[0] == 100_000 * k
        assert struct.unpack_from("<dd", p, 5) == (8.0 + k, 1200.0)
    assert slave.handle(bytes([CMD["START_STOP_SYNCH"], 0])) == b"\xff"
    assert slave.event(0, 0) == []
    assert slave.handle(bytes([CMD["WRITE_DAQ"], 0xFF, 8, 0, 0, 0, 0, 0])) in (
        err("ERR_OUT_OF_RANGE"), err("ERR_ACCESS_DENIED"))


@pytest.mark.unit
def test_event_channels_with_six_cylinders():
    six = a2l.ecu_map(6)
    assert six.events == ((0, "cycle"), *((c, f"cyl{c}") for c in range(1, 7)))
    slave = XcpSlave(six)
    slave.handle(bytes([CMD["CONNECT"], 0]))
    assert slave.handle(bytes([CMD["GET_DAQ_EVENT_INFO"], 0, 3, 0]))[0] == 0xFF
    assert slave.handle(bytes([CMD["UPLOAD"], 4])) == b"\xffcyl3"
    assert slave.handle(bytes([CMD["GET_DAQ_EVENT_INFO"], 0, 7, 0])) == err("ERR_OUT_OF_RANGE")
    daq_setup(slave, [six.measurement("CA50_true_cyl3").address], event=3)
    slave.set_measurement("CA50_true_cyl3", 9.5)
    assert slave.event(0, 0) == [] and struct.unpack_from("<d", slave.event(3, 0)[0], 5) == (9.5,)


@pytest.mark.unit
def test_fuzzed_packets_never_break_the_slave():
    """Bounded fuzzing: random and mutated packets; every answer is a valid response."""
    rng = random.Random(22)
    slave, _ = connected()
    seeds = [bytes([c]) + bytes(rng.randrange(256) for _ in range(7)) for c in CMD.values()]
    for i in range(20_000):
        if i % 3 == 0:
            p = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 12)))
        else:
            p = bytearray(rng.choice(seeds))
            for _ in range(rng.randrange(1, 4)):
                p[rng.randrange(len(p))] = rng.randrange(256)
            p = bytes(p[:rng.randrange(1, len(p) + 1)])
        r = slave.handle(p)
        assert r is None or (r[0] in (0xFF, 0xFE) and len(r) <= a2l.MAX_CTO), (p, r)
        if i % 97 == 0:
            slave.event(rng.randrange(3), i)
        if not slave.connected:
            slave.handle(bytes([CMD["CONNECT"], 0]))
    slave.handle(bytes([CMD["DISCONNECT"]]))
    assert slave.handle(bytes([CMD["CONNECT"], 0]))[0] == 0xFF
    assert slave.characteristic("CA50_ref_offset") in (0.0,) or \
        -5.0 <= slave.characteristic("CA50_ref_offset") <= 5.0


class RawMaster:
    """A minimal XCP-on-TCP master on a socket (what a foreign tool does)."""

    def __init__(self, port):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        self.ctr = 0

    def send(self, packet: bytes):
        self.sock.sendall(struct.pack("<HH", len(packet), self.ctr) + packet)
        self.ctr += 1

    def receive(self) -> bytes:
        header = self.sock.recv(4, socket.MSG_WAITALL)
        n, _ = struct.unpack("<HH", header)
        return self.sock.recv(n, socket.MSG_WAITALL) if n else b""

    def cmd(self, *data) -> bytes:
        self.send(bytes(data))
        return self.receive()

    def close(self):
        self.sock.close()


@pytest.fixture
def server():
    slave = XcpSlave(ECU, "ecu")
    srv = XcpTcpServer(slave, "127.0.0.1", 0)
    yield srv
    srv.close()


@pytest.mark.unit
def test_tcp_serves_one_master_and_refuses_a_second(server):
    assert server.port > 0 and server.host == "127.0.0.1"
    first = RawMaster(server.port)
    assert first.cmd(CMD["CONNECT"], 0)[0] == 0xFF
    second = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    try:
        second.sendall(struct.pack("<HH", 2, 0) + bytes([CMD["CONNECT"], 0]))
        answer = second.recv(16)
    except (ConnectionResetError, BrokenPipeError):
        answer = b""  # closed by the slave before or after our bytes arrived
    assert answer == b""  # unanswered
    second.close()
    assert server.refused_masters == 1
    assert first.cmd(CMD["GET_STATUS"])[0] == 0xFF  # the first one is still served
    first.close()
    deadline = time.monotonic() + 10
    while server.client is not None and time.monotonic() < deadline:
        time.sleep(0.02)
    again = RawMaster(server.port)  # after the first left, a new master is welcome
    assert again.cmd(CMD["CONNECT"], 0)[0] == 0xFF
    again.close()


@pytest.mark.unit
def test_tcp_survives_garbage_and_oversized_frames(server):
    rng = random.Random(5)
    m = RawMaster(server.port)
    assert m.cmd(CMD["CONNECT"], 0)[0] == 0xFF
    m.send(bytes(300))  # LEN 300 > MAX_CTO: refused with ERR_CMD_SYNTAX
    assert m.receive() == err("ERR_CMD_SYNTAX")
    for _ in range(300):  # anything but DISCONNECT (after which GET_STATUS is not answered)
        m.send(bytes([rng.randrange(0xFE)]) + bytes(rng.randrange(256)
                                                    for _ in range(rng.randrange(0, 20))))
    m.send(bytes([CMD["GET_STATUS"]]))
    while True:  # every fuzz packet was answered or ignored; GET_STATUS comes back last
        r = m.receive()
        if r[:1] == b"\xff" and len(r) == 6:
            break
    m.close()
    m2 = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    m2.sendall(bytes(rng.randrange(256) for _ in range(5000)))  # not even framed
    m2.close()
    time.sleep(0.2)
    assert server.thread.is_alive()
    ok = RawMaster(server.port)
    assert ok.cmd(CMD["CONNECT"], 0)[0] == 0xFF
    ok.close()


@pytest.mark.unit
def test_parse_address():
    assert parse_address("5555") == ("127.0.0.1", 5555)
    assert parse_address("0.0.0.0:6000") == ("0.0.0.0", 6000)
    for bad in ("x", "host:", "1:70000"):
        with pytest.raises(ValueError, match="--xcp"):
            parse_address(bad)


class UdpMaster:
    """A minimal XCP-on-UDP master."""

    def __init__(self, port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(5)
        self.port, self.ctr = port, 0

    def cmd(self, *data):
        packet = bytes(data)
        self.sock.sendto(struct.pack("<HH", len(packet), self.ctr) + packet,
                         ("127.0.0.1", self.port))
        self.ctr += 1
        frame, _ = self.sock.recvfrom(65536)
        n, _ = struct.unpack_from("<HH", frame)
        return frame[4:4 + n]

    def close(self):
        self.sock.close()


@pytest.mark.unit
def test_udp_serves_one_master_and_tcp_waits_for_it(server):
    assert server.udp is not None
    server.slave.set_measurement("CA50_measured", 6.5)
    m = UdpMaster(server.port)
    assert m.cmd(CMD["CONNECT"], 0)[0] == 0xFF
    r = m.cmd(CMD["SHORT_UPLOAD"], 8, 0, 0, *struct.pack("<I", CA50))
    assert struct.unpack("<d", r[1:]) == (6.5,)
    other = UdpMaster(server.port)
    with pytest.raises(socket.timeout):
        other.sock.settimeout(0.5)
        other.cmd(CMD["CONNECT"], 0)  # ignored while the first is connected
    tcp = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    try:
        answer = tcp.recv(16)
    except ConnectionResetError:
        answer = b""
    assert answer == b""  # refused as well
    tcp.close()
    daq_setup(server.slave, [CA50])
    server.event(0, 1234)
    frame, _ = m.sock.recvfrom(65536)  # the DAQ packet comes by UDP
    assert struct.unpack_from("<I", frame, 5)[0] == 1234
    assert m.cmd(CMD["DISCONNECT"]) == b"\xff"
    time.sleep(0.7)  # the server loop lets the UDP master go
    other.sock.settimeout(5)
    assert other.cmd(CMD["CONNECT"], 0)[0] == 0xFF
    m.close()
    other.close()


@pytest.mark.unit
def test_a_busy_port_is_one_clear_error(server, tmp_path):
    from dualfuel_ros.ros.run import start_xcp
    with pytest.raises(ValueError, match=rf"--xcp 127.0.0.1:{server.port}: cannot listen") as e:
        start_xcp(f"127.0.0.1:{server.port}", 1, tmp_path / "ecu.a2l")
    assert "\n" not in str(e.value) and not (tmp_path / "ecu.a2l").exists()


@pytest.mark.graph
@pytest.mark.parametrize("cylinders", [1, 3])
def test_node_assembles_each_cycle_from_the_kth_messages(cylinders):
    """The xcp_slave node's bookkeeping, fed by hand (no DDS traffic): one event per cycle and
    per firing, the image holding cycle k's values, old messages forgotten."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    from dualfuel_ros.nodes import topics as T
    from dualfuel_ros.nodes.xcp_slave import CYCLE_END, XcpSlaveNode
    from dualfuel_ros.ros.context import shared_context
    ecu = a2l.ecu_map(cylinders)
    srv = XcpTcpServer(XcpSlave(ecu), "127.0.0.1", 0, udp=False)
    events = []
    srv.event = lambda ch, ts: events.append((ch, ts, srv.slave.measurement(
        "CA50_true" if cylinders == 1 else f"CA50_true_cyl{max(ch, 1)}")))
    node = XcpSlaveNode(srv, context=shared_context(), namespace="xcp_unit")
    try:
        n = 600
        for k in range(n):
            node._on_clock(Clock(clock=Time(sec=k // 10, nanosec=(k % 10) * 100_000_000)))
            node._on(T.CA50_REF, Float64(data=8.0 + k))
            for c in range(1, cylinders + 1):
                node._on(T.in_cylinder(T.P_IVC, c, cylinders), Float64(data=3.0 + k))
                for topic in CYCLE_END:
                    node._on(T.in_cylinder(topic, c, cylinders), Float64(data=100 * c + k))
        cycle = [e for e in events if e[0] == 0]
        assert len(cycle) == n and [e[1] for e in cycle] == [100_000 * k for k in range(n)]
        if cylinders > 1:
            for c in range(1, cylinders + 1):
                mine = [e for e in events if e[0] == c]
                assert [e[2] for e in mine] == [100.0 * c + k for k in range(n)]
        else:
            assert [e[2] for e in cycle] == [100.0 + k for k in range(n)]
        assert srv.slave.measurement("CA50_ref") == 8.0 + n - 1
        assert srv.slave.measurement("Cycle") == n - 1
        assert max(len(v) for _, v in node.series.values()) < 300  # trimmed
    finally:
        node.destroy_node()
        srv.close()
