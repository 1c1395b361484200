"""Process faults in --processes mode: a crashed or hung node is detected and named, Ctrl-C and
SIGTERM end every node and leave a complete, readable bag."""

import contextlib
import os
import re
import signal
import subprocess

import pytest

from dualfuel_ros.cases import load_case
from dualfuel_ros.ros.graph import graph_nodes
from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.resources import config_path

from graph_helpers import BIN, wait_for

pytestmark = pytest.mark.graph


def start_run(tmp_path, *extra):
    log = (tmp_path / "run.log").open("w")
    proc = subprocess.Popen([str(BIN / "dualfuel"), "run", "config/cases/case1.yaml", "--out", str(tmp_path / "out"),
                             "--processes", "--realtime", *extra], stdout=log, stderr=subprocess.STDOUT,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    return proc, tmp_path / "run.log"


def child_pid(parent, module):
    out = subprocess.run(["pgrep", "-P", str(parent), "-f", module], capture_output=True, text=True).stdout.split()
    return int(out[0]) if out else None


def node_children(parent):
    return subprocess.run(["pgrep", "-P", str(parent), "-f", "dualfuel_ros.nodes"],
                          capture_output=True, text=True).stdout.split()


def kill_run(proc):
    """End a run the test gave up on, its nodes first: killed alone they would keep a graph
    running in this worker's domain (it would drive the next test's nodes)."""
    if proc.poll() is None:
        for pid in node_children(proc.pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(pid), signal.SIGKILL)
        proc.kill()
        proc.wait(timeout=30)


def recorded_cycles(log) -> int:
    """The latest cycle count of the run's progress line (cycles recorded so far)."""
    counts = re.findall(r"adaptive: cycle (\d+)", log.read_text())
    return int(counts[-1]) if counts else 0


def wait_running(log, cycles=1):
    """Until ``cycles`` cycles have been recorded."""
    assert wait_for(lambda: recorded_cycles(log) >= cycles, timeout=60), log.read_text()


@pytest.mark.parametrize("how, when, expect", [
    (signal.SIGKILL, "running", "node egr_estimator exited with status -9 during the run"),
    (signal.SIGSTOP, "running", "node egr_estimator stopped responding"),
    # hung while it starts, before its first heartbeat, while the plant and the other nodes run
    (signal.SIGSTOP, "starting", "node egr_estimator stopped responding"),
])
def test_crashed_or_hung_node_stops_the_run_and_is_named(tmp_path, how, when, expect):
    proc, log = start_run(tmp_path)
    try:
        if when == "running":
            wait_running(log)
        assert wait_for(lambda: child_pid(proc.pid, "dualfuel_ros.nodes.egr_estimator"), timeout=30)
        os.kill(child_pid(proc.pid, "dualfuel_ros.nodes.egr_estimator"), how)
        proc.wait(timeout=60)
    finally:
        kill_run(proc)
    text = log.read_text()
    assert proc.returncode == 2 and expect in text and "Traceback" not in text, text
    assert not node_children(proc.pid)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_stops_every_node_and_leaves_a_readable_bag(tmp_path, sig):
    proc, log = start_run(tmp_path)
    try:
        wait_running(log, cycles=15)
        children = node_children(proc.pid)
        case = load_case(config_path("cases", "case1.yaml"))
        assert len(children) == len(graph_nodes(case, case.controllers[0]))  # plant ... shadows
        proc.send_signal(sig)
        proc.wait(timeout=60)
    finally:
        kill_run(proc)
    text = log.read_text()
    assert proc.returncode == 130 and "interrupted" in text and "Traceback" not in text, text
    for pid in children:
        assert not os.path.exists(f"/proc/{pid}") or "zombie" in open(f"/proc/{pid}/status").read().lower()
    data = read_bag(tmp_path / "out" / "bag" / "adaptive")
    cycles = len(data[T.resolve(T.CLOCK)])
    assert 10 <= cycles < 100
    assert len(data[T.resolve(T.CA50)]) >= cycles - 1   # complete up to the cycle in flight at the signal
    stamps = [s for s, _ in data[T.resolve(T.CA50)]]
    assert stamps == sorted(stamps)
