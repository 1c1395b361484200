"""The SOI-window measurement (dualfuel_ros.bench.window) counts what ran inside each window."""

import pytest

from dualfuel_ros.bench.window import windows

pytestmark = pytest.mark.unit


def test_callbacks_are_counted_in_the_window_of_their_own_cylinder():
    log = [(0.5, 0.6, 0.1, "before"), (1.0, 1.2, 0.2, "estimate"), (1.5, 1.6, 0.05, "soi"),
           (2.1, 2.2, 0.1, "after"), (3.1, 3.4, 0.3, "estimate")]
    ivc = [(1.0, 1), (3.0, 2), (3.0, 1)]          # cylinder 1 twice, cylinder 2 never booked
    booked = [(1.8, 1), (2.5, 2), (3.5, 1)]       # cylinder 2's booking is before its IVC
    w = windows(log, ivc, booked, skip=0)
    assert [round(d) for d in w["delays_ms"]] == [800, 500]
    assert sorted(w["callbacks"]) == ["estimate", "soi"]
    assert w["callbacks"]["estimate"]["per_window"] == 1.0      # once in each of 2 windows
    assert w["callbacks"]["soi"]["per_window"] == 0.5
    assert w["callbacks"]["estimate"]["cpu_us"] == pytest.approx(0.25e6)


def test_each_cylinder_has_its_windows_and_the_time_its_tick_ran_before_its_ivc_data():
    log = [(0.9, 1.05, 0.1, "plant:timer"), (2.0, 2.1, 0.05, "plant:timer")]
    ivc = [(1.0, 1), (2.05, 2)]
    booked = [(1.5, 1), (2.3, 2)]
    w = windows(log, ivc, booked, skip=0)
    assert sorted(w["cylinders"]) == [1, 2]
    assert w["cylinders"][1]["delays_ms"] == pytest.approx([500.0])
    assert w["cylinders"][1]["lead_ms"] == pytest.approx([100.0])
    assert w["cylinders"][2]["lead_ms"] == pytest.approx([50.0])
