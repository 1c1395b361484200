"""The measurements behind the combined law's defaults, rerunnable.

docs/controllers.md, "How the combined law's defaults were chosen", quotes this command:

    python -m dualfuel_ros.studies.combined_tuning [--decay 0.5 0.7] [--prior 0 10 40]
        [--drift 0.01 0.02] [--lag 0 1] [--seeds 8] [--workers 2] [--variability] [--sensors]
        [--unseen-default 3]  (--sensors [N]: seeds 0 .. N-1)

For each combination of drift-rate decay phi (``FilterSettings.rate_decay``), nominal input-noise
prior weight (``noise_prior``), steady drift (``drift_sd``) and O2-lag compensation
(``lag_compensation``), everything else at its default,
through the graph's loop without ROS (``sim/loop.py``, the graph bit for bit):

- every condition of Table A's cases 1-6 and of ``config/cases/unseen/`` (exact sensors) against
  the combined law's targets (+-0.1 CAD steady-state error, settled within 5 cycles after a
  ramp, overshoot at most 0.5 CAD): the conditions that miss, with their numbers;
- the noise test (``noise.yaml``, CA50 noise 0.5 CAD, exact inputs; 6 s as test_combined_loop):
  SD and mean of the true CA50 error from 1 s on;
- ``noise_realistic.yaml`` (CA50 noise 0.5 CAD and the default IVC and O2 sensors) with seeds
  0 .. ``--seeds`` - 1: the combined law's SD and mean, and its SD over the adaptive law's in
  the same run (each driving alone);
- with ``--variability``: the variability tests' SD ratios to the feedforward's (20-s runs);
- with ``--sensors [N]``: ``unseen/egr_step_speed_step`` (seeds 0 .. N - 1, N = 1 by default)
  with the sensors of :data:`SENSOR_VARIANTS`: the defaults (its ``sensors: ideal`` pin removed),
  exact sensors but the O2 sensors' 0.1-s lag, the defaults with exact O2 sensors, the defaults
  with O2 sensors without lag (each condition that misses is listed);
- with ``--unseen-default N``: every unseen case with the default sensors (its pin removed),
  seeds 0 .. N - 1: per condition its overshoot (CAD) and settling cycles after the ramp
  (``X``: a target missed), and the conditions after a change that miss.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import multiprocessing

import numpy as np

from dualfuel_ros.cases import case_document, load_case, parse_case
from dualfuel_ros.control.combined import FilterSettings
from dualfuel_ros.resources import config_path
from dualfuel_ros.sim.loop import run_loop
from dualfuel_ros.sim.metrics import run_metrics
from dualfuel_ros.studies import combined as cr

_O2 = ("o2_ambient", "o2_intake", "o2_exhaust")
SENSOR_VARIANTS = {
    "default": {},
    "o2_lag": {"default": "ideal", **{s: {"lag": 0.1} for s in _O2}},
    "exact_o2": {s: {} for s in _O2},
    "o2_no_lag": {s: {"noise": 0.001, "resolution": 0.0001} for s in _O2},
}
"""``plant.sensors`` of the ``--sensors`` runs: the defaults; exact sensors but the O2 sensors'
0.1-s lag; the defaults but exact O2 sensors; the defaults but O2 sensors without lag."""


def _case(name: str, sensors=None, **changes):
    parts = name.split("/")
    case = load_case(config_path("cases", *parts[:-1], f"{parts[-1]}.yaml"))
    if sensors is not None:
        doc = case_document(case)
        doc.setdefault("plant", {})["sensors"] = sensors
        case = parse_case(doc, case.path)
    return dataclasses.replace(case, **changes)


def _run(case, controller: str, decay: dict | None) -> dict:
    """``decay``: the FilterSettings fields to change (None: the defaults)."""
    alone = dataclasses.replace(case, controllers=(controller,), shadow=False)
    options = None if decay is None or controller != "combined" else \
        {"combined": {"settings": FilterSettings(**decay)}}
    return run_loop(alone, controller, step_options=options).traces


def _late(tr: dict) -> np.ndarray:
    ok = np.isfinite(tr["ca50"]) & (tr["time"] >= cr.LATE)
    return (tr["ca50"] - tr["ca50_ref"])[ok]


def _verdicts(case, decay):
    """Run ``case`` with the combined law: (index, metrics, target verdict) per condition."""
    tr = _run(case, "combined", decay)
    m = run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"], np.isfinite(tr["ca50"]),
                    case)
    return [(i, cond, cr.condition_targets(i, cond, case, tr))
            for i, cond in enumerate(m["conditions"])]


def _job(job):
    kind, name, decay, seed = job
    if kind == "unseen_default":
        cells = [(v["met"], cond["overshoot"], v["after"])
                 for _, cond, v in _verdicts(_case(name, {}, seed=seed), decay)]
        return kind, (name, seed), cells
    if kind == "targets":
        variant, seed = seed if isinstance(seed, tuple) else (seed, 0)
        case = _case(name, SENSOR_VARIANTS.get(variant), seed=seed) if variant else _case(name)
        misses = []
        for i, cond, v in _verdicts(case, decay):
            if not v["met"]:
                sse = cond["steady_state_error"]
                label = name if variant is None else f"{name} ({variant} sensors, seed {seed})"
                misses.append(f"{label} condition {i + 1}: error {sse['min']:+.3f} .. "
                              f"{sse['max']:+.3f}, settled {v['after']} after the ramp, "
                              f"overshoot {cond['overshoot']:.3f}")
        return kind, name, misses
    if kind == "noise":
        e = _late(_run(_case("noise", duration=6.0), "combined", decay))
        return kind, name, (float(np.std(e)), float(np.mean(e)))
    if kind == "realistic":
        case = _case("noise_realistic", seed=seed)
        e = _late(_run(case, "combined", decay))
        a = _late(_run(case, "adaptive", None))
        return kind, seed, (float(np.std(e)), float(np.mean(e)), float(np.std(e) / np.std(a)))
    case = _case(name)
    sd = {c: float(np.std(_late(_run(case, c, decay)))) for c in ("feedforward", "combined")}
    return kind, name, sd["combined"] / sd["feedforward"]


def jobs(decay: dict, seeds: int, variability: bool, sensors: int = 0,
         unseen_default: int = 0) -> list:
    """Return the runs of one setting: (kind, case name, decay, seed or sensor variant)."""
    names = [f"case{i}" for i in range(1, 7)] + [f"{cr.UNSEEN_FOLDER}/{c.name}"
                                                 for c in cr.unseen_cases()]
    out = [("targets", n, decay, None) for n in names] + [("noise", "noise", decay, None)]
    out += [("realistic", "noise_realistic", decay, s) for s in range(seeds)]
    if variability:
        out += [("variability", n, decay, None) for n in cr.VARIABILITY_CASES]
    out += [("targets", f"{cr.UNSEEN_FOLDER}/egr_step_speed_step", decay, (v, seed))
            for v in SENSOR_VARIANTS for seed in range(sensors)]
    out += [("unseen_default", f"{cr.UNSEEN_FOLDER}/{c.name}", decay, seed)
            for c in cr.unseen_cases() for seed in range(unseen_default)]
    return out


def _print_unseen_default(rows) -> None:
    """Print the ``--unseen-default`` runs: one line per case and seed, then a summary."""
    if not rows:
        return
    print("  unseen cases, default sensors (per condition: overshoot CAD / settled cycles "
          "after the ramp, X = a target missed):")
    for (name, seed), cells in rows:
        print(f"    {name.split('/')[-1]:20s} seed {seed}: " + "  ".join(
            f"{'' if met else 'X'}{o:.2f}/{'-' if after is None else after}"
            for met, o, after in cells))
    starts = [cells[0] for _, cells in rows]
    later = [c for _, cells in rows for c in cells[1:]]
    for label, group in (("starts", starts), ("conditions after a change", later)):
        missed = [c for c in group if not c[0]]
        print(f"    {label}: {len(missed)} of {len(group)} miss; largest overshoot "
              f"{max(c[1] for c in group):.3f}; over 0.5: {sum(c[1] > 0.5 for c in group)}; "
              f"settled > 5 or never: {sum(c[2] is None or c[2] > 5 for c in group)}")


def main(argv=None) -> int:
    """Run the settings and print what each gives."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--decay", type=float, nargs="+", default=[FilterSettings().rate_decay])
    p.add_argument("--prior", type=int, nargs="+", default=[FilterSettings().noise_prior],
                   help="noise_prior: weight of the nominal input noise, cycles (0 = none)")
    p.add_argument("--drift", type=float, nargs="+", default=[FilterSettings().drift_sd],
                   help="drift_sd: the model error's steady drift per cycle, CAD")
    p.add_argument("--lag", type=int, nargs="+", choices=(0, 1),
                   default=[int(FilterSettings().lag_compensation)],
                   help="lag_compensation: 1 undoes the O2 sensors' nominal lag, 0 does not")
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--unseen-default", type=int, default=0, metavar="N",
                   help="also every unseen case with the default sensors, seeds 0 .. N-1")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--variability", action="store_true")
    p.add_argument("--sensors", type=int, nargs="?", const=1, default=0, metavar="N",
                   help="egr_step_speed_step with each SENSOR_VARIANTS entry, seeds 0 .. N-1 "
                        "(N = 1 without a number)")
    a = p.parse_args(argv)
    with multiprocessing.Pool(a.workers) as pool:
        for decay, prior, drift, lag in itertools.product(a.decay, a.prior, a.drift, a.lag):
            changes = {"rate_decay": decay, "noise_prior": prior, "drift_sd": drift,
                       "lag_compensation": bool(lag)}
            res = pool.map(_job, jobs(changes, a.seeds, a.variability, a.sensors,
                                      a.unseen_default))
            print(f"== rate_decay {decay:g}, noise_prior {prior}, drift_sd {drift:g}, "
                  f"lag_compensation {bool(lag)}")
            _print_unseen_default([(key, r) for kind, key, r in res
                                   if kind == "unseen_default"])
            misses = [m for kind, _, r in res if kind == "targets" for m in r]
            print(f"  conditions missing a target: {len(misses)}")
            for m in misses:
                print(f"    {m}")
            for kind, name, r in res:
                if kind == "noise":
                    print(f"  noise test: SD {r[0]:.3f}, mean {r[1]:+.3f} CAD")
                elif kind == "variability":
                    print(f"  {name}: SD ratio to the feedforward {r:.4f}")
            rows = [r for kind, _, r in res if kind == "realistic"]
            if rows:
                print("  noise_realistic seeds 0-%d: SD %s (max %.3f), mean %s, SD/adaptive max "
                      "%.3f" % (len(rows) - 1, " ".join(f"{r[0]:.3f}" for r in rows),
                                max(r[0] for r in rows), " ".join(f"{r[1]:+.3f}" for r in rows),
                                max(r[2] for r in rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
