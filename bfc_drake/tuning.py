"""A small documented grid over the baseline's main gains (issue: fair tuning).

Each grid point is the scenario with its stabilizer set to `scenario.baseline`
(FeetDampingConfig) and the named fields overridden; runs are scored by (fell,
−fall time, max CoM error), so a setting that stands beats one that falls, and a
later fall beats an earlier one.
"""

import copy
import dataclasses as dc
import itertools
import json
from pathlib import Path

from bfc_drake.simulate import run

DEFAULT_GRID = {
    "A_cop": [[0.01, 0.01], [0.03, 0.03], [0.1, 0.1]],
    "omega_z": [0.0, 10.0, 20.0],  # 0: from the contacts (dcm.zmp_lag_from_contact)
}


def _score(m: dict):
    fell = bool(m.get("fell"))
    return (fell, -(m.get("fall_time_s") or m.get("duration_s") or 0.0), m.get("com_error_max_m") or 1e9)


def tune_baseline(scenario, out_dir: Path, grid: dict | None = None, progress=False) -> dict:
    """Run the grid; write `tuning.json` and `tuning.md`; return the best config and table."""
    grid = grid or DEFAULT_GRID
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    keys = list(grid)
    rows = []
    best = None
    for values in itertools.product(*(grid[k] for k in keys)):
        variant = copy.deepcopy(scenario)
        variant.record = False
        cfg = dc.replace(copy.deepcopy(scenario.baseline), **dict(zip(keys, values, strict=True)))
        variant.stabilizer = cfg
        r = run(variant, None, progress=progress, controller_label="feet damping")
        m = r.metrics
        row = {**dict(zip(keys, values, strict=True)), "fell": m["fell"], "fall_time_s": m["fall_time_s"],
               "com_error_max_m": m["com_error_max_m"], "com_error_final_m": m["com_error_final_m"],
               "friction_ratio_max": max((c["friction_ratio_max"] for c in m["contacts"].values()),
                                         default=None),
               "omega_z_used": getattr(getattr(r.handles, "stabilizer", None), "omega_z", None)}
        rows.append(row)
        if best is None or _score(m) < _score(best[1]):
            best = (cfg, m, row)
    (out / "tuning.json").write_text(json.dumps({"scenario": scenario.name, "grid": rows,
                                                 "best": best[2]}, indent=2, default=str))
    (out / "tuning.md").write_text(tuning_markdown(scenario.name, keys, rows, best[2]))
    return {"best_config": best[0], "best_row": best[2], "rows": rows}


def tuning_markdown(name, keys, rows, best_row) -> str:
    head = keys + ["ω_z used", "fell", "max CoM error (mm)", "final (mm)", "max friction ratio"]
    lines = [f"# Baseline tuning grid on {name}", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    for r in rows:
        mark = " **(best)**" if r is best_row else ""
        fell = f"yes at {r['fall_time_s']:.2f} s" if r["fell"] else "no"
        cells = [str(r[k]) for k in keys] + [
            "-" if r["omega_z_used"] is None else f"{r['omega_z_used']:.2f}", fell + mark,
            f"{1000 * r['com_error_max_m']:.1f}", f"{1000 * r['com_error_final_m']:.1f}",
            "-" if r["friction_ratio_max"] is None else f"{r['friction_ratio_max']:.3f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
