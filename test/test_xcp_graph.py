"""Graph tests with real clients: pyxcp as the master of a run, the bag exported to MDF4/CSV."""

import csv
import socket
import re
import struct
import threading
import time

import numpy as np
import pytest

from dualfuel_ros.cases import load_case
from dualfuel_ros.ros.graph import run_graph
from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.ros.run import start_xcp, traces_from_bag

from graph_helpers import write_case

pytestmark = pytest.mark.graph

DAQ_NAMES = ("CA50_true", "CA50_measured", "SOI_applied", "Cycle")


def a2l_address(text, kind, name):
    m = re.search(rf"/begin {kind} {name} .*?(?:ECU_ADDRESS|VALUE) (0x[0-9A-F]+)", text, re.S)
    return int(m.group(1), 16)


@pytest.fixture(scope="module")
def xcp_run(tmp_path_factory):
    from pyxcp import Master
    from pyxcp.config import create_application_from_config, reset_application, set_application
    from pyxcp.daq_stim import DaqList, DaqOnlinePolicy

    out = tmp_path_factory.mktemp("xcp")
    case = load_case(write_case(out / "x.yaml", duration=6.0, change_at=5.9,
                                change={"ca50_ref": 8.0}, controllers=("adaptive",),
                                shadow=False))
    server = start_xcp("127.0.0.1:0", 1, out / "ecu.a2l")
    text = (out / "ecu.a2l").read_text()  # written before the first cycle
    addr = {n: a2l_address(text, "MEASUREMENT", n) for n in DAQ_NAMES}
    offset = a2l_address(text, "CHARACTERISTIC", "CA50_ref_offset")
    samples = []

    class Collect(DaqOnlinePolicy):
        def initialize(self):
            pass

        def finalize(self):
            pass

        def on_daq_list(self, daq_list, ts0, ts1, payload):
            samples.append((ts1, list(payload)))

    daq = DaqList(name="cycle", event_num=0, stim=False, enable_timestamps=True,
                  measurements=[(n, addr[n], 0, "F64") for n in DAQ_NAMES], priority=0,
                  prescaler=1)
    app = create_application_from_config(
        {"Transport": {"Eth": {"host": "127.0.0.1", "port": server.port, "protocol": "TCP"}},
         "General": {"disable_error_handling": True}})
    set_application(app)  # the DAQ policy reads the global application (not sys.argv)
    policy = Collect([daq])
    master = Master("eth", config=app, policy=policy)
    polled, written = [], {}
    try:
        master.transport.connect()  # the TCP connection (what ``with Master(...)`` does)
        master.connect()
        ident = master.identifier(1)
        policy.setup()
        policy.start()

        def calibrate():  # polling, then a download once the engine fires
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                cycle = struct.unpack("<d", master.shortUpload(8, addr["Cycle"]))[0]
                polled.append(struct.unpack("<d", master.shortUpload(8, addr["CA50_true"]))[0])
                if cycle >= 5:
                    master.setMta(offset)
                    master.download(struct.pack("<d", 2.0))
                    master.setMta(offset)
                    written["cycle"] = cycle
                    written["readback"] = struct.unpack("<d", master.upload(8))[0]
                    return
                time.sleep(0.002)

        thread = threading.Thread(target=calibrate)
        thread.start()
        run = run_graph(case, "adaptive", out / "bag", xcp=server)
        thread.join(timeout=60)
        deadline = time.monotonic() + 20
        while len(samples) < run.cycles and time.monotonic() < deadline:
            time.sleep(0.05)
        policy.stop()
        master.disconnect()
    finally:
        master.close()
        server.close()
        reset_application()
    return {"run": run, "samples": samples, "polled": polled, "written": written,
            "ident": ident, "names": [h[0] for h in daq.headers], "out": out}


def test_pyxcp_connects_polls_and_gets_the_a2l_name(xcp_run):
    assert xcp_run["ident"] == "ecu"
    assert xcp_run["polled"] and xcp_run["written"]["readback"] == 2.0


def test_daq_list_on_the_cycle_event_gives_every_cycle_with_its_time(xcp_run):
    run, samples = xcp_run["run"], xcp_run["samples"]
    tr = traces_from_bag(run.bag)
    assert len(samples) == run.cycles
    col = {n: i for i, n in enumerate(xcp_run["names"])}
    got = np.array([s[1] for s in samples])
    assert np.array_equal(got[:, col["CA50_true"]], tr["ca50"], equal_nan=True)
    assert np.array_equal(got[:, col["SOI_applied"]], tr["soi_applied"])
    assert np.allclose(np.array([s[0] for s in samples]) * 1e-9, tr["time"], atol=1e-6)


def test_a_download_moves_the_reference_and_the_engine_by_2_cad(xcp_run):
    run = xcp_run["run"]
    tr = traces_from_bag(run.bag)
    ref = tr["ca50_ref"]
    k = int(np.argmax(ref > 9.0))
    assert k >= 5 and set(ref[:k]) == {8.0} and set(ref[k:]) == {10.0}
    assert tr["ca50"][-1] == pytest.approx(10.0, abs=0.3)
    events = read_bag(run.bag, {"/ecu/calibration"})["/ecu/calibration"]
    assert len(events) == 1 and '"source": "xcp"' in events[0][1].data
    assert events[0][0] <= int(round(tr["time"][k] * 1e9))  # stamped when it happened


def test_mdf4_export_equals_the_bag(xcp_run, tmp_path):
    from asammdf import MDF

    from dualfuel_ros.cli import main
    bag = xcp_run["run"].bag
    assert main([f"export", str(bag), "--mdf4", str(tmp_path / "run.mf4"),
                 "--csv", str(tmp_path / "run.csv")]) == 0
    data = read_bag(bag)
    mdf = MDF(tmp_path / "run.mf4")
    try:
        names = {c.name for g in mdf.groups for c in g.channels}
        floats = [t for t, msgs in data.items() if hasattr(msgs[0][1], "data")
                  and isinstance(msgs[0][1].data, float)]
        assert len(floats) >= 20
        for topic in floats:
            sig = mdf.get(topic)
            values = np.array([m.data for _, m in data[topic]])
            assert np.array_equal(sig.samples, values, equal_nan=True), topic
            assert np.array_equal(sig.timestamps, [s / 1e9 for s, _ in data[topic]]), topic
        ca50 = mdf.get("/engine/ca50")
        assert ca50.unit == "CAD" and "50 %" in ca50.comment
        assert mdf.get("/engine/p_ivc").unit == "bar"
        assert mdf.get("calibration/CA50_ref_offset").samples.tolist() == [2.0]
        p = mdf.get("/engine/cylinder_pressure")
        trace = data["/engine/cylinder_pressure"]
        width = len(trace[0][1].data)
        assert p.samples.size == width * len(trace) and p.unit == "bar"
        assert np.array_equal(p.samples[width:2 * width], trace[1][1].data)
        group = next(g for g in mdf.groups
                     if any(c.name == "/engine/cylinder_pressure" for c in g.channels))
        master = group.channels[0]
        assert (master.name, master.unit, master.sync_type) == ("crank_angle", "CAD", 2)
        assert "/engine/cylinder_pressure/theta" in names
    finally:
        mdf.close()
    rows = list(csv.reader(open(tmp_path / "run.csv")))
    header = rows[0]
    assert header[0] == "time [s]" and "/engine/ca50 [CAD]" in header
    i = header.index("/engine/ca50 [CAD]")
    col = [float(r[i]) for r in rows[1:]]
    assert np.array_equal(col, [m.data for _, m in data["/engine/ca50"]], equal_nan=True)
    assert (tmp_path / "run_traces.csv").stat().st_size > 0


def test_export_refuses_a_missing_bag_with_one_line(tmp_path, capsys):
    from dualfuel_ros.cli import main
    assert main(["export", str(tmp_path / "nothing"), "--mdf4", str(tmp_path / "x.mf4")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("dualfuel export: error:") and "\n" not in err


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dualfuel_run_xcp_with_a_raw_master_and_mdf4(tmp_path):
    """The user's path: ``dualfuel run CASE --xcp PORT --mdf4``, a foreign master on raw TCP
    using the A2L's addresses, the bag's MDF4 beside it."""
    from asammdf import MDF

    from graph_helpers import start, stop
    case = write_case(tmp_path / "long.yaml", duration=15.0, change_at=14.9,
                      change={"ca50_ref": 8.0}, controllers=("adaptive",), shadow=False)
    port = free_port()
    proc = start(["dualfuel", "run", str(case), "--out", str(tmp_path / "out"), "--xcp",
                  str(port), "--mdf4"])
    try:
        a2l_file = tmp_path / "out" / "ecu.a2l"
        deadline = time.monotonic() + 120
        while not a2l_file.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        text = a2l_file.read_text()
        assert f"0x0100 {port} ADDRESS" in text
        m = socket.create_connection(("127.0.0.1", port), timeout=20)
        ctr = 0

        def cmd(*data):
            nonlocal ctr
            m.sendall(struct.pack("<HH", len(data), ctr) + bytes(data))
            ctr += 1
            n, _ = struct.unpack("<HH", m.recv(4, socket.MSG_WAITALL))
            return m.recv(n, socket.MSG_WAITALL)

        def read(name, kind="MEASUREMENT"):
            r = cmd(0xF4, 8, 0, 0, *struct.pack("<I", a2l_address(text, kind, name)))
            assert r[0] == 0xFF, r
            return struct.unpack("<d", r[1:])[0]

        assert cmd(0xFF, 0)[0] == 0xFF
        while not read("Cycle") >= 10 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert np.isfinite(read("CA50_measured"))
        offset = a2l_address(text, "CHARACTERISTIC", "CA50_ref_offset")
        assert cmd(0xF6, 0, 0, 0, *struct.pack("<I", offset)) == b"\xff"
        assert cmd(0xF0, 8, *struct.pack("<d", 2.0)) == b"\xff"
        assert read("CA50_ref_offset", "CHARACTERISTIC") == 2.0
        cmd(0xFE)
        m.close()
        proc.wait(timeout=300)
    finally:
        code, out = stop(proc)
    assert code == 0, out
    bag = tmp_path / "out" / "bag" / "adaptive"
    tr = traces_from_bag(bag)
    k = int(np.argmax(tr["ca50_ref"] > 9.0))
    assert k > 10 and tr["ca50"][-1] - tr["ca50"][k - 1] == pytest.approx(2.0, abs=0.3)
    mdf = MDF(bag.with_suffix(".mf4"))
    try:
        sig = mdf.get("/engine/ca50")
        assert sig.unit == "CAD" and np.array_equal(sig.samples, tr["ca50"], equal_nan=True)
    finally:
        mdf.close()
