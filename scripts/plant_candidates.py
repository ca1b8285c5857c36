"""The candidate search behind the named plants (docs/plant.md, "Named plants").

Registers each candidate of a small grid over the plausible parameters that the paper's
evidence constrains (pour-to-pour variability, glug-limited flow, wrist speed), measures
its evidence with `uamcts.studies.plant_comparison.plant_evidence` and prints one line per
candidate with the selection rule's verdict. The rule was fixed before any candidate ran:

1. the oracle ceiling (MCTS on the noise-free plant) succeeds in at least 29 of 30 trials
   (the paper's UA-MCTS-1 reached 100 % with the 40- and 10-point GPs);
2. the oracle's mean number of actions is at most 1.8 (the paper's MCTS: 1.2-1.8);
3. among those, Table I closest to the paper's: the smallest sum over the four sizes of
   |log(MSE / paper MSE)| for the GP (`gp`).

Usage: python scripts/plant_candidates.py [--data-seeds 3] [--trials 30]
(one process: the candidates are registered in this process only).
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import math
import warnings
from dataclasses import replace

from uamcts.pouring.paper import TABLE1_MSE
from uamcts.pouring.plants import PlantSpec, plant_config, register_plant, with_variability
from uamcts.studies.plant_comparison import EvidenceSettings, plant_evidence

SCALES = (0.0, 0.15, 0.3)  # of table1's pour-to-pour variability
GLUG_CAPS = (75.0, 110.0)  # ml/s
SPEEDS = (1.0, 2.0)  # rad/s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-seeds", type=int, default=3)
    parser.add_argument("--trials", type=int, default=30)
    args = parser.parse_args()
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore")
    settings = EvidenceSettings(data_seeds=args.data_seeds, trials=args.trials)
    base = plant_config("table1")
    rows = []
    for scale, cap, speed in itertools.product(SCALES, GLUG_CAPS, SPEEDS):
        name = f"candidate-v{scale:g}-q{cap:g}-w{speed:g}"
        cfg = replace(with_variability(base, scale), glug_cap_ml_s=cap, angular_speed_rad_s=speed)
        register_plant(PlantSpec(name, "a candidate", cfg))
        ev = plant_evidence(name, settings, jobs=1)
        o = ev["oracle_mcts"]
        t1 = ev["table1"]["gp"]
        dist = sum(abs(math.log(t1[str(s)] / TABLE1_MSE[s])) for s in TABLE1_MSE)
        ok = o["success"] * args.trials >= args.trials - 1 and o["actions_mean"] <= 1.8
        rows.append({"name": name, "ok": ok, "table1_distance": dist, **ev})
        print(
            f"{name:<28} oracle {100 * o['success']:3.0f} % {o['actions_mean']:.2f} act  "
            f"spread {ev['pour_spread']['mean_std']:.2f}  gp "
            + "/".join(f"{v:.1f}" for v in t1.values())
            + "  gp-paper "
            + "/".join(f"{v:.1f}" for v in ev["table1"]["gp-paper"].values())
            + f"  dist {dist:.2f}  {'meets 1-2' if ok else '-'}",
            flush=True,
        )
    chosen = min((r for r in rows if r["ok"]), key=lambda r: r["table1_distance"], default=None)
    print("chosen:", chosen["name"] if chosen else "none meets rules 1 and 2")
    print(json.dumps([{k: r[k] for k in ("name", "ok", "table1_distance")} for r in rows]))


if __name__ == "__main__":
    main()
