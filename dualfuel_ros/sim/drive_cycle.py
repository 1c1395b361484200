"""The drive-cycle case, config/cases/drive_cycle.yaml: ten minutes of heavy-duty transients.

It is generated from a seeded description, so anyone can rebuild it.

It follows the structure of the US EPA heavy-duty FTP transient engine cycle (40 CFR 86,
Appendix I (f)): four segments, New York Non-Freeway (light urban traffic, frequent stops),
Los Angeles Non-Freeway (crowded urban traffic, few stops), Los Angeles Freeway (crowded
expressway: sustained high speed and load) and New York Non-Freeway again. The FTP's 1199 s are
compressed to 4 x 150 s; within each segment the normalised speed and load (0-100 %) move by
ramps between random levels drawn from the segment's character (ranges, hold times, share of
idle), not the FTP's per-second values.

Normalised speed and load map to the case's signals, for this single-cylinder plant: speed
800 rpm (0 %, idle) to 1800 rpm (100 %); with L the load fraction, boost p_im_gauge = 0.3 + 2.7 L
bar, t_im = 305 + 25 L K, diesel pilot phi_di = 0.15 + 0.2 L, natural gas phi_ng = 0.05 + 0.6 L
(the gas share grows with load), EGR 0.35 - 0.25 L, and the reference CA50 8 + 2 L CAD aTDC
(later phasing at high load).

    python -m dualfuel_ros.sim.drive_cycle > config/cases/drive_cycle.yaml
"""

from __future__ import annotations

import sys

import numpy as np
import yaml

SEED = 1199
SEGMENT_SECONDS = 150.0
SEGMENTS = (
    # name, speed % range, load % range, hold s range, share of idle events
    ("New York Non-Freeway", (5.0, 45.0), (5.0, 90.0), (3.0, 8.0), 0.35),
    ("Los Angeles Non-Freeway", (20.0, 70.0), (10.0, 80.0), (4.0, 10.0), 0.10),
    ("Los Angeles Freeway", (55.0, 95.0), (30.0, 95.0), (8.0, 20.0), 0.0),
    ("New York Non-Freeway", (5.0, 45.0), (5.0, 90.0), (3.0, 8.0), 0.35),
)


def signals(speed_pct: float, load_pct: float) -> dict:
    """Map a normalised speed and load (0-100 %) to case signals, rounded as in a case file."""
    load = load_pct / 100.0
    return {"speed": round(800.0 + 10.0 * speed_pct, 1), "p_im_gauge": round(0.3 + 2.7 * load, 3),
            "t_im": round(305.0 + 25.0 * load, 1), "phi_di": round(0.15 + 0.2 * load, 4),
            "phi_ng": round(0.05 + 0.6 * load, 4), "egr": round(0.35 - 0.25 * load, 4),
            "ca50_ref": round(8.0 + 2.0 * load, 3)}


def events(rng: np.random.Generator):
    """(start s, ramp s, speed %, load %) of every change, segment by segment."""
    t = 0.0
    for i, (_, speed, load, hold, idle) in enumerate(SEGMENTS):
        end = (i + 1) * SEGMENT_SECONDS
        while True:
            dwell = float(rng.uniform(*hold))
            if t + dwell > end:
                break
            ramp = round(float(rng.uniform(1.0, min(3.0, dwell - 0.5))), 2)
            if rng.random() < idle:
                s, ld = 0.0, float(rng.uniform(0.0, 5.0))
            else:
                s, ld = float(rng.uniform(*speed)), float(rng.uniform(*load))
            yield round(t, 2), ramp, s, ld
            t += dwell
        t = max(t, end)


def document() -> dict:
    """Build the drive-cycle case file as a YAML document."""
    rng = np.random.default_rng(SEED)
    changes = [{"at": at, "ramp": ramp, "set": signals(s, ld)} for at, ramp, s, ld in events(rng)
               if at > 0.0]
    return {"name": "drive_cycle",
            "description": "Heavy-duty transient drive cycle, 600 s: the four segments of the US "
                           "FTP heavy-duty transient cycle (NYNF, LANF, LAFY, NYNF), 150 s each",
            "duration": 4 * SEGMENT_SECONDS, "seed": 0, "controllers": ["adaptive", "feedforward"],
            "shadow": True, "initial": signals(0.0, 2.0), "changes": changes}


HEADER = """# Heavy-duty transient drive cycle: 600 s in the four segments of the US EPA heavy-duty
# FTP transient engine cycle (NYNF, LANF, LAFY, NYNF; 40 CFR 86 Appendix I (f)), each
# compressed to 150 s, normalised speed/load mapped to this engine (see
# dualfuel_ros/sim/drive_cycle.py). Generated, do not edit:
#   python -m dualfuel_ros.sim.drive_cycle > config/cases/drive_cycle.yaml
# Run: dualfuel run config/cases/drive_cycle.yaml
"""


def text() -> str:
    """Return the file's text: the header comment and the document."""
    return HEADER + yaml.safe_dump(document(), sort_keys=False, default_flow_style=None, width=99)


def main() -> int:
    """Print the case file."""
    sys.stdout.write(text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
