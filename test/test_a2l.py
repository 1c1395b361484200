"""The generated A2L: parsed by pya2ldb, its addresses the XCP slave's, per-cylinder entries."""

import re

import pytest

from dualfuel_ros.mcd import a2l
from dualfuel_ros.control.characteristics import CHARACTERISTICS

pytestmark = pytest.mark.unit

REQUIRED = ("CA50_measured", "CA50_true", "CA50_ref", "SOI_cmd", "SOI_applied", "EGR_estimate",
            "P_IVC", "T_IVC", "Speed", "SOI_adaptive", "alpha_adaptive", "beta_adaptive",
            "SOI_feedforward", "SOI_combined", "offset_combined")


@pytest.fixture(scope="module")
def parsed(tmp_path_factory):
    pya2l = pytest.importorskip("pya2l")
    from pya2l import model
    path = tmp_path_factory.mktemp("a2l") / "ecu.a2l"
    a2l.write_a2l(path, 1, "127.0.0.1", 5555)
    session = pya2l.import_a2l(str(path), in_memory=True, progress_bar=False, loglevel="ERROR")
    return session, model, path


def test_pya2ldb_reads_measurements_with_their_addresses(parsed):
    session, model, _ = parsed
    ecu = a2l.ecu_map(1)
    found = {m.name: m for m in session.query(model.Measurement).all()}
    assert set(found) == {m.name for m in ecu.measurements}
    for name in REQUIRED:
        m = found[name]
        assert m.datatype == "FLOAT64_IEEE"
        assert m.ecu_address.address == ecu.measurement(name).address
    units = {c.name: c.unit for c in session.query(model.CompuMethod).all()}
    assert units[found["CA50_measured"].conversion] == "CAD"
    assert units[found["P_IVC"].conversion] == "bar"
    assert units[found["T_IVC"].conversion] == "K"
    assert units[found["Speed"].conversion] == "rpm"


def test_pya2ldb_reads_the_characteristics_with_their_limits(parsed):
    session, model, _ = parsed
    ecu = a2l.ecu_map(1)
    found = {c.name: c for c in session.query(model.Characteristic).all()}
    assert set(found) == set(CHARACTERISTICS)
    c = found["CA50_ref_offset"]
    assert (c.type, c.deposit, c.lowerLimit, c.upperLimit) == ("VALUE", "RL_FLOAT64", -5.0, 5.0)
    assert c.address == ecu.characteristic("CA50_ref_offset").address
    layout = session.query(model.RecordLayout).filter_by(name="RL_FLOAT64").one()
    assert layout.fnc_values.datatype == "FLOAT64_IEEE"


def test_mod_par_mod_common_and_if_data_xcp(parsed):
    session, model, path = parsed
    assert session.query(model.ModPar).one().epk.identifier == a2l.EPK
    assert session.query(model.ModCommon).one().byte_order.byteOrder == "MSB_LAST"
    text = path.read_text()
    assert re.search(r'/begin XCP_ON_TCP_IP\s+0x0100 5555 ADDRESS "127.0.0.1"', text)
    assert f"{a2l.MAX_CTO} {a2l.MAX_DTO} BYTE_ORDER_MSB_LAST ADDRESS_GRANULARITY_BYTE" in text
    assert '/begin EVENT "engine cycle" "cycle" 0 DAQ' in text
    assert "/begin A2ML" in text


def test_six_cylinders_have_per_cylinder_entries_and_events():
    ecu = a2l.ecu_map(6)
    names = {m.name for m in ecu.measurements}
    for c in range(1, 7):
        for base in ("CA50_measured", "CA50_true", "SOI_cmd", "SOI_applied", "P_IVC", "T_IVC",
                     "SOI_adaptive"):
            assert f"{base}_cyl{c}" in names
    assert "CA50_measured" not in names and "Speed" in names and "CA50_ref" in names
    m = ecu.measurement("CA50_true_cyl3")
    assert m.topic == "cyl3/engine/ca50" and m.address == a2l.MEASUREMENT_BASE + 3 * 0x1000 + 8
    assert len({x.address for x in ecu.measurements}) == len(ecu.measurements)
    text = a2l.a2l_text(ecu)
    assert '/begin EVENT "firing of cylinder 6" "cyl6" 6 DAQ' in text
    assert re.search(r"MEASUREMENT CA50_true_cyl3 .*?EVENT 3 ", text, re.S)
    # cylinder 1's addresses are those of a one-cylinder ECU, so tools keep their layouts
    one = a2l.ecu_map(1)
    assert ecu.measurement("CA50_true_cyl1").address == one.measurement("CA50_true").address


def test_cli_writes_the_a2l(tmp_path, capsys):
    from dualfuel_ros.cli import main
    out = tmp_path / "x" / "mine.a2l"
    assert main(["a2l", "--out", str(out), "--cylinders", "2", "--xcp", "0.0.0.0:6000"]) == 0
    text = out.read_text()
    assert "CA50_measured_cyl2" in text and '6000 ADDRESS "0.0.0.0"' in text
    assert main(["a2l", "--case", "config/cases/six_cylinder/analyzer_balancing.yaml"]) == 0
    assert "CA50_measured_cyl6" in capsys.readouterr().out
    assert main(["a2l", "--xcp", "nope"]) == 2
    assert "error: --xcp" in capsys.readouterr().err


def test_every_float64_topic_of_the_graph_is_a_measurement(monkeypatch):
    """A per-cycle topic is measurable (and exported) as soon as topics.py has it; the tables
    of a2l.py give the package's own ones their units."""
    from dualfuel_ros.nodes import topics as T
    ecu = a2l.ecu_map(1)
    measured = {m.topic for m in ecu.measurements}
    floats = [t for t, kind in T.graph_types(1).items() if kind == "std_msgs/msg/Float64"]
    assert set(floats) <= measured
    named = {s.topic: s for s in a2l.signals() if s.unit}
    for t in (T.CA50, T.CA50_MEASURED, T.CA50_REF, T.SOI_CMD, T.SOI_APPLIED, T.P_IVC, T.T_IVC,
              T.SPEED, T.EGR_ESTIMATE, *T.COMBUSTION.values()):
        assert t in named, t
    # a new topic gets a measurement named after it, placed where topics.py puts it
    monkeypatch.setitem(T.TYPES, "engine/new_thing", "std_msgs/msg/Float64")
    new = a2l.ecu_map(2).measurement("engine_new_thing")
    assert new.cylinder == 0 and new.signal.unit == ""
    assert a2l.ecu_map(2).measurement("CA50_true_cyl1").address == \
        ecu.measurement("CA50_true").address


def test_get_id_4_uploads_the_a2l_itself(tmp_path):
    import struct

    from dualfuel_ros.mcd.xcp import CMD, XcpSlave
    path = a2l.write_a2l(tmp_path / "ecu.a2l")
    slave = XcpSlave(a2l.ecu_map(1), "ecu", str(path))
    slave.handle(bytes([CMD["CONNECT"], 0]))
    r = slave.handle(bytes([CMD["GET_ID"], 4]))
    size = struct.unpack_from("<I", r, 4)[0]
    assert size == path.stat().st_size
    data = b"".join(slave.handle(bytes([CMD["UPLOAD"], min(200, size - i)]))[1:]
                    for i in range(0, size, 200))
    assert data == path.read_bytes()
