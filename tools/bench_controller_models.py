"""Bench a scenario's closed loop with each controller model, back to back in one process.

    python tools/bench_controller_models.py scenarios/a_two_feet_push.yaml \
        [--controllers bfc,regulated,mpc] [--duration 2] [--rounds 2] [--json runs/bench/models.json]

For each controller (`bfc-drake bench --controllers`'s labels; none: the scenario's own),
`bench_scenario` runs with `controller_model: drake` and `pinocchio`, in ABBA order over
`--rounds` (drake, pinocchio, pinocchio, drake, ...), so that a drift of the machine's load
during the process weighs on both alike; timings on a shared machine vary by ±20 % from one
process to the next, so only runs of one process are compared. Prints per controller and
model the medians over the rounds: the controller stack per tick, the plant step, their
ratio (and the stack over the plant step pooled over both models' runs: the plant does not
depend on the controller's model), and the systems that read the kinematics (medians per
tick; the MPC's re-plan, which runs every few ticks, its mean per tick).
"""

import argparse
import dataclasses as dc
import json
import statistics
from pathlib import Path

from bfc_drake.config.loading import load_scenario
from bfc_drake.experiments import bench
from bfc_drake.experiments.compare import controller_variants

MODELS = ("drake", "pinocchio")
SYSTEMS = ("state_estimator", "whole_body_qp", "passivity_torque", "stabilizer", "mpc_solve",
           "internal_force_regulator")
# Per tick, each system's median; the MPC's re-plan runs every few ticks: its mean.
_STAT = {"mpc_solve": "mean"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--controllers", default=None)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--json", default="runs/bench/controller_models.json")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    variants = (controller_variants(scenario, args.controllers.split(",")) if args.controllers
                else {"scenario": scenario})
    order = [m for r in range(args.rounds) for m in (MODELS if r % 2 == 0 else MODELS[::-1])]  # ABBA
    reports = []
    for label, variant in variants.items():
        for model in order:
            s = dc.replace(variant, duration=args.duration, record=False, controller_model=model)
            r = bench.bench_scenario(s)
            reports.append({"controller": label, "controller_model": model, **r})
    print("| controller | model | stack / tick (ms) | plant step (ms) | stack / plant "
          "| stack / pooled plant | " + " | ".join(SYSTEMS) + " |")
    print("|---" * (6 + len(SYSTEMS)) + "|")
    for label in variants:
        # The plant step does not depend on the controller's model: pooled over both.
        pooled = statistics.median(r["plant_step_ms"] for r in reports if r["controller"] == label)
        for model in MODELS:
            runs = [r for r in reports if r["controller"] == label and r["controller_model"] == model]

            def median(get, runs=runs):
                return statistics.median(get(r) for r in runs)

            systems = [median(lambda r, n=n: (r["systems_ms"].get(n) or {}).get(_STAT.get(n, "median"), 0.0))
                       for n in SYSTEMS]
            stack, plant = median(lambda r: r["controller_tick_ms"]), median(lambda r: r["plant_step_ms"])
            ratio = median(lambda r: r["controller_to_plant"])
            print(f"| {label} | {model} | {stack:.3f} | {plant:.3f} | {ratio:.2f} | {stack / pooled:.2f} | "
                  + " | ".join(f"{v:.3f}" for v in systems) + " |")
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(reports, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
