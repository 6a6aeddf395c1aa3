#!/usr/bin/env python3
"""Contact tessellations: plant-step cost at a run's own states, and the stiffness.

For each corner layout (`corners`: 2 × 2 cm patches of 1 × 1 cells, 2 triangles;
`corners_2x1`: 4; `corners_2x2`: 8, the earlier default) and `flat`:

- the plant step at the states, torques and pushes of a run's `log.npz` (made with
  `bfc-drake run SCENARIO`; any layout), sampled evenly, one step each, the layouts
  interleaved (`profiling.time_plant_steps`, as `bfc-drake bench --compare-layout`);
- k_z, k_roll, k_pitch measured in the plant (`identification.measure_contact_stiffness`)
  for a foot (stand_two_feet RF), a palm on the table (stand_four_table RH) and the
  palm on the 45° panel (stand_four_noncoplanar LH), relative to `corners_2x2`.

    python diagrams/tessellation_study.py [runs/a_two_feet_push/log.npz] [--scenario a_two_feet_push]
        [--samples 300] [--repeats 3] [--duration 2]

Without a log, the scenario is run first (`--duration` s, no recording) for its states.

Prints a Markdown table.
"""

import argparse
import dataclasses as dc

import numpy as np

from bfc_drake.config.loading import load_scenario
from bfc_drake.config.schema import LAYOUTS
from bfc_drake.experiments.bench import push_forces
from bfc_drake.experiments.profiling import time_plant_steps
from bfc_drake.identification import measure_contact_stiffness
from bfc_drake.plant.assembly import make_contact_plant
from bfc_drake.resources import SCENARIOS_DIR
from bfc_drake.robot.contact_model import patch_layout, read_obj_triangles
from bfc_drake.robot.humanoid import SOLE_SIZE

CONTACTS = [("stand_two_feet", "RF"), ("stand_four_table", "RH"), ("stand_four_noncoplanar", "LH")]
REFERENCE = "corners_2x2"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", nargs="?", default=None,
                    help="a run's log.npz (its states are the samples); default: run the scenario")
    ap.add_argument("--duration", type=float, default=2.0, help="the run's duration without a log")
    ap.add_argument("--scenario", default="a_two_feet_push", help="the run's scenario (repository name)")
    ap.add_argument("--samples", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    scenario = load_scenario(SCENARIOS_DIR / f"{args.scenario}.yaml")
    if args.log is None:
        from bfc_drake.loop import simulate

        run = simulate.run(dc.replace(scenario, duration=args.duration, record=False), None,
                           record=False, progress=False)
        log, source = run.log, f"a {args.duration:g} s run"
    else:
        log, source = np.load(args.log), args.log
    n = len(log["t"])
    pick = np.unique(np.linspace(0, n - 2, min(args.samples, n - 1)).round().astype(int))
    x = np.hstack([log["q"], log["v"]])[pick]
    tau = log["tau"][pick]
    plants = {lay: make_contact_plant(dc.replace(scenario, contact_layout=lay)) for lay in LAYOUTS}
    forces = push_forces(scenario, plants[LAYOUTS[0]].plant, log["t"][pick])
    cost = time_plant_steps(plants, x, tau, forces, repeats=args.repeats)
    ref_cost = np.median(cost[REFERENCE])
    stiffness = {}
    for lay in LAYOUTS:
        for name, contact in CONTACTS:
            sc = dc.replace(load_scenario(SCENARIOS_DIR / f"{name}.yaml"), contact_layout=lay)
            stiffness[lay, contact] = measure_contact_stiffness(sc, contact)["measured"]
    print(f"Plant step at {len(pick)} states of {source} ({args.scenario}), one step each, layouts "
          "interleaved; stiffness measured in the plant, relative to corners_2x2.\n")
    print("| layout | triangles per sole | plant step median (ms) | p99 (ms) | vs corners_2x2 | "
          + " | ".join(f"{c} k_z, k_roll, k_pitch (Δ %)" for _, c in CONTACTS) + " |")
    print("|---|---|---|---|---|" + "---|" * len(CONTACTS))
    for lay in LAYOUTS:
        tri = sum(len(read_obj_triangles(p.mesh)) for p in patch_layout("sole", lay, SOLE_SIZE))
        cells = []
        for _, contact in CONTACTS:
            m, r = stiffness[lay, contact], stiffness[REFERENCE, contact]
            cells.append(", ".join(f"{m[k]:.2f} ({100 * (m[k] / r[k] - 1):+.2f})"
                                   for k in ("k_z", "k_roll", "k_pitch")))
        c = 1000 * cost[lay]
        print(f"| {lay} | {tri} | {np.median(c):.3f} | {np.percentile(c, 99):.3f} | "
              f"{np.median(cost[lay]) / ref_cost:.2f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
