"""Helpers for the loop tier: whole cases through the loop without DDS (sim/loop.py).

The loop is bit for bit the lockstep graph (test_loop.py's equivalence test, graph tier), so a
behaviour of a case (settling, shadow mode, fault responses, balancing) is checked here on its
traces, with the metrics ``dualfuel run`` computes from a bag, and the controllers' health
messages (what their nodes publish on /diagnostics) recorded from the same step code.
"""

import dataclasses

from dualfuel_ros.cases import Case, load_case
from dualfuel_ros.control.steps import ControllerStep
from dualfuel_ros.sim.loop import run_loop
from dualfuel_ros.ros.run import _metrics, _nonfinite
from dualfuel_ros.resources import config_path


@dataclasses.dataclass
class LoopResult:
    """One controller's loop run: traces (as ``traces_from_bag``), metrics (as ``run_case``),
    and the health messages of every controller step, in order: (step OUTPUT, cycle, level,
    message)."""

    traces: dict
    metrics: dict
    messages: list

    def diagnostics(self, output: str | None = None) -> list[str]:
        """The health messages (of the step publishing ``output``, or of every step)."""
        return [m for o, _, _, m in self.messages if output is None or o == output]


def run_case_loop(case, controllers=None, **kwargs) -> dict[str, LoopResult]:
    """Run each controller of ``case`` (a Case, a path, or a name of config/cases) driving,
    as ``dualfuel run`` does, through the loop; ``kwargs`` go to ``run_loop``."""
    if not isinstance(case, Case):
        case = load_case(case if str(case).endswith(".yaml") else config_path("cases",
                                                                              f"{case}.yaml"))
    out = {}
    for controller in controllers or case.controllers:
        messages = []
        original = ControllerStep.step

        def recording(self, k, named, _orig=original):
            soi, level, message = _orig(self, k, named)
            messages.append((self.OUTPUT, k, level, message))
            return soi, level, message

        ControllerStep.step = recording
        try:
            tr = run_loop(case, controller, **kwargs).traces
        finally:
            ControllerStep.step = original
        metrics = _metrics(tr, case)
        metrics["nonfinite_ca50_fired"] = _nonfinite(tr)
        out[controller] = LoopResult(tr, metrics, messages)
    return out


def fault_case(name: str) -> Case:
    """A case of config/cases/faults/."""
    return load_case(config_path("cases", "faults", f"{name}.yaml"))
