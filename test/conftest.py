import os
import sys
from pathlib import Path

import pytest


ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))



def domain_for(environ, pid: int) -> int:
    """The DDS domain of this test process: every pytest process and every pytest-xdist worker
    gets its own, so parallel runs never see each other's graphs.

    The base is ``ROS_DOMAIN_ID`` if the environment sets it (CI sets 7), else ``1 + pid % 100``;
    xdist worker ``gwN`` adds N (the controller's base, which the workers inherit). Only 0-101
    are safe on Linux: higher domain IDs put the DDS ports into the ephemeral port range, where
    participants intermittently fail to discover each other, so the result wraps into 1-100.
    """
    base = environ.get("ROS_DOMAIN_ID", "").strip()
    base = int(base) if base.isdigit() else 1 + pid % 100
    worker = environ.get("PYTEST_XDIST_WORKER", "")
    index = int(worker[2:]) if worker.startswith("gw") and worker[2:].isdigit() else 0
    return 1 + (base - 1 + index) % 100


os.environ["ROS_DOMAIN_ID"] = str(domain_for(os.environ, os.getpid()))
os.environ.setdefault("MPLBACKEND", "Agg")

TIERS = ("unit", "loop", "graph", "slow")
"""The test tiers of pytest.ini: every test carries exactly one."""


def tier_problems(items) -> list[str]:
    """Name every collected test that carries no tier marker or more than one."""
    problems = []
    for item in items:
        tiers = sorted({m.name for m in item.iter_markers() if m.name in TIERS})
        if len(tiers) != 1:
            problems.append(f"{item.nodeid}: tiers {tiers or 'none'}; exactly one of "
                            f"{', '.join(TIERS)} (pytest.mark.<tier>)")
    return problems


COLLECTED: list = []
"""Every test collected in this session, before -m and -k deselect any (test_tiers.py)."""


HEAVY_FIRST = (
    "test/test_report.py::",
    "test/test_calibration.py::test_shipped_calibration_is_what_calibrate_produces",
    "test/test_bench_smoke.py::",
    "test/test_loop.py::test_loop_and_dualfuel_run_give_identical_traces",
    "test/test_loop.py::test_previous_cycle_egr_estimate_gives_identical_traces_in_graph_processes_and_loop",
    "test/test_process_faults.py::",
    "test/test_live.py::test_live_client_during_realtime_run",
    "test/test_qos_namespaces.py::test_two_namespaced_runs_in_one_domain_are_independent",
    "test/test_sweep.py::",
    "test/test_six_cylinders.py::",
    "test/test_xcp_graph.py::",
    "test/test_analyzer_graph.py::",
    "test/test_executables.py::",
    "test/test_graph.py::",
)
"""Node-id prefixes of the longest tests (``--durations``), longest first: ``make test`` hands
them to its pytest-xdist workers before the rest, so no long test starts last while the other
worker idles."""


def heavy_rank(nodeid: str) -> int:
    """The position of the test in :data:`HEAVY_FIRST`, or its length for every other test."""
    return next((i for i, prefix in enumerate(HEAVY_FIRST) if nodeid.startswith(prefix)),
                len(HEAVY_FIRST))


def shared_fixture_group(item) -> str | None:
    """The module of the test if it uses a module- or session-scoped fixture that a test file
    defines (a whole run shared by its tests): such tests go to one xdist worker together
    (``--dist loadgroup``), so the run is made once, not once per worker."""
    infos = getattr(item, "_fixtureinfo", None)
    for name in getattr(infos, "names_closure", ()):
        for fixturedef in infos.name2fixturedefs.get(name, ()):
            if fixturedef.scope in ("module", "session") and fixturedef.baseid.endswith(".py"):
                return Path(fixturedef.baseid).stem
    return None


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Keep the whole collection for test_tiers.py (this hook runs before deselection), group
    the tests that share a run (:func:`shared_fixture_group`) and put the longest first."""
    loadgroup = getattr(config.option, "loadgroup", False)  # an xdist worker, --dist loadgroup
    for item in items:
        group = shared_fixture_group(item)
        if group:
            item.add_marker(pytest.mark.xdist_group(group))
            if loadgroup:
                _name_group(item, group)
    items.sort(key=lambda item: heavy_rank(item.nodeid))
    COLLECTED[:] = list(items)


def _name_group(item, group: str) -> None:
    """Suffix the test's node id with ``@group``, what xdist's scheduler groups by.

    pytest-xdist 3.8 does this itself by assigning ``item._nodeid``, which pytest 9 no longer
    reads (a node's id is ``item._id``): without this, tests of one group ran on both workers
    and a shared run (the quick report, 94 s) was made twice.
    """
    from _pytest.nodeid import NodeId

    if "@" not in item.nodeid:
        item._id = NodeId.parse(f"{item.nodeid}@{group}")
