"""Helpers for the tests that start ROS graphs."""

import os
import subprocess
import sys
import time
from pathlib import Path

import yaml

BIN = Path(sys.executable).parent


def write_case(path, duration=3.0, change_at=1.5, change=None, controllers=("adaptive", "feedforward"),
               shadow=True, ramp=0.0, **initial):
    init = dict(speed=1200, p_im_gauge=2.0, t_im=300, phi_di=0.4, phi_ng=0.4, egr=0.25, ca50_ref=8.0)
    init.update(initial)
    doc = {"name": Path(path).stem, "description": "test case", "duration": duration, "seed": 0,
           "controllers": list(controllers), "shadow": shadow, "initial": init,
           "changes": [{"at": change_at, "ramp": ramp, "set": change or {"ca50_ref": 9.0}}]}
    Path(path).write_text(yaml.safe_dump(doc))
    return Path(path)


def start(cmd, **kwargs):
    """Start a command of the venv (a node executable or dualfuel) with output captured."""
    exe = [str(BIN / cmd[0]), *cmd[1:]]
    return subprocess.Popen(exe, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"), **kwargs)


def stop(proc, sig=2, timeout=20):
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return proc.returncode, out


def wait_for(predicate, timeout=20.0, step=0.05, spin=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if spin is not None:
            spin()
        if predicate():
            return True
        time.sleep(0 if spin else step)
    return False


def run_case_graph(case, out, controller=None):
    """One controller's run of ``dualfuel run`` (``ros.run.run_case``) without the figure that
    no test of it reads: the case written to ``out`` (what the test bench plays), one lockstep
    graph with ``controller`` (default: the case's first) driving, recorded to
    ``out/bag/<controller>``, and run_case's metrics of its traces (with ``late_soi`` from the
    plant and ``nonfinite_ca50_fired``). Returns ``(GraphRun, traces, metrics)``."""
    from dualfuel_ros.cases import materialise
    from dualfuel_ros.ros.graph import run_graph
    from dualfuel_ros.ros.run import _metrics, _nonfinite, traces_from_bag
    out = Path(out)
    case = materialise(case, out)   # as run_case does
    controller = controller or case.controllers[0]
    run = run_graph(case, controller, out / "bag" / controller, log_dir=out / "logs")
    tr = traces_from_bag(run.bag, cylinders=case.cylinders)
    metrics = _metrics(tr, case)
    metrics.update(late_soi=int(run.plant_status.get("late_soi", 0) or 0),
                   nonfinite_ca50_fired=_nonfinite(tr))
    return run, tr, metrics
