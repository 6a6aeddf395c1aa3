#!/usr/bin/env python3
"""Where a run's fixed cost goes: from the command's start to its first simulated step, per
scenario file, as `bfc-drake run` spends it (docs/results/setup_time.md, "What a run costs before
its first step").

Each scenario runs in a fresh interpreter (so that the imports and the compiled kernels'
loading count), with timers around the parts of the build:

- `imports`: `import bfc_drake.loop.simulate` (pydrake, numba's kernels from its cache);
- `posture (IK)`: `plant.posture.initial_posture`;
- `station`: the rest of `loop.station.add_station` (plant, pads, sensors, pushes);
- `designs`: `loop.controller.make_stabilizer` (the LQR, the MPC's QPs, a motion's reference
  and gains and tables, cold or from the design cache), with `reference (cold)`, the part
  of it that a design cache miss builds (`_motion_design`);
- `diagram`: the rest of `build_diagram` (the other systems, wiring, `Build`);
- `first step`: the simulator, its initialization and the first 1 ms step.

    python tools/fixed_costs.py scenarios/*.yaml [--no-cache | --cache-dir DIR] [--json out.json]

Timers are wall clock (`time.perf_counter`); run on an idle machine.
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

_CHILD = r'''
import json, sys, time
t_start = time.perf_counter()
import bfc_drake.loop.simulate  # noqa: F401
t_imports = time.perf_counter() - t_start
from pydrake.systems.analysis import Simulator

import bfc_drake
from bfc_drake.loop import controller, diagram, station
from bfc_drake.systems import tracking_balance_force

parts = {}


def timed(module, name, label):
    fn = getattr(module, name)

    def wrapper(*a, **k):
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            parts[label] = parts.get(label, 0.0) + time.perf_counter() - t0
    setattr(module, name, wrapper)


timed(station, "initial_posture", "posture (IK)")
timed(diagram, "add_station", "station+IK")
timed(controller, "make_stabilizer", "designs")
timed(tracking_balance_force, "_motion_design", "reference (cold)")
scenario = bfc_drake.load_scenario(sys.argv[1])
t0 = time.perf_counter()
handles = diagram.build_diagram(scenario)
build = time.perf_counter() - t0
t0 = time.perf_counter()
sim = Simulator(handles.diagram)
diagram.set_initial_state(handles, sim.get_mutable_context())
sim.Initialize()
sim.AdvanceTo(scenario.time_step)
first = time.perf_counter() - t0
out = {"imports": t_imports, "posture (IK)": parts.get("posture (IK)", 0.0),
       "station": parts.get("station+IK", 0.0) - parts.get("posture (IK)", 0.0),
       "designs": parts.get("designs", 0.0), "reference (cold)": parts.get("reference (cold)", 0.0),
       "diagram": build - parts.get("station+IK", 0.0) - parts.get("designs", 0.0),
       "first step": first, "total": time.perf_counter() - t_start}
print(json.dumps(out))
'''

COLUMNS = ("imports", "posture (IK)", "station", "designs", "reference (cold)", "diagram", "first step",
           "total")


def measure(scenario: Path, env: dict) -> dict:
    r = subprocess.run([sys.executable, "-c", _CHILD, str(scenario)], env=env, capture_output=True,
                       text=True, timeout=1800)
    if r.returncode != 0:
        raise RuntimeError(f"{scenario}: {r.stderr.strip().splitlines()[-1] if r.stderr else r.returncode}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenarios", nargs="+", type=Path)
    ap.add_argument("--no-cache", action="store_true", help="the design cache off (every design cold)")
    ap.add_argument("--cache-dir", help="this design cache folder (e.g. a fresh one: cold, then warm)")
    ap.add_argument("--json", type=Path, help="also write the rows here")
    a = ap.parse_args()
    env = dict(os.environ)
    if a.no_cache:
        env["BFC_DRAKE_CACHE_DIR"] = "off"
    elif a.cache_dir:
        env["BFC_DRAKE_CACHE_DIR"] = a.cache_dir
    rows = {}
    print("| scenario | " + " | ".join(COLUMNS) + " |")
    print("|---|" + "---:|" * len(COLUMNS))
    for s in a.scenarios:
        rows[s.stem] = measure(s, env)
        print(f"| {s.stem} | " + " | ".join(f"{rows[s.stem][c]:.2f}" for c in COLUMNS) + " |", flush=True)
    if a.json:
        a.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
