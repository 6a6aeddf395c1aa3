"""A small documented grid over the baseline's main gains (a fair tuning of the baseline).

Each grid point is the scenario with its stabilizer set to `scenario.baseline`
(FeetDampingConfig) and some fields overridden. Runs are scored by (fell, −fall
time, friction ratio ≥ `SLIP_RATIO`, max CoM error): a setting that stands beats one
that falls, a later fall beats an earlier one, and among those that stand, one that
keeps its feet well inside the friction cone beats one that nearly slides.

The default grid: the DCM gain k_p (explicit gains, k_i = 10, k_d = 0.5 as mc_rtc's
JVRC1) × the CoP admittance A_cop, plus pole placement (mc_rtc's poles −10, −5, −1)
with ω_z from the soft contacts (`zmp_lag.zmp_lag_from_contact`) or the rigid-ground 10.
"""

import copy
import dataclasses as dc
import itertools
import json
from pathlib import Path

from bfc_drake.experiments.compare import MotionControllerError, baseline_variant
from bfc_drake.loop import interrupt
from bfc_drake.loop.simulate import run

SLIP_RATIO = 0.8


def default_grid() -> list[dict]:
    points = [{"gains_mode": "explicit", "k_p": k_p, "A_cop": [a, a]}
              for k_p, a in itertools.product([2.0, 5.0, 10.0], [0.01, 0.03, 0.1])]
    points += [{"gains_mode": "pole_placement", "omega_z": w, "A_cop": [0.01, 0.01]}
               for w in (0.0, 10.0)]  # 0: ω_z from the contacts
    return points


def _score(m: dict):
    fell = bool(m.get("fell"))
    ratio = max((c["friction_ratio_max"] for c in (m.get("contacts") or {}).values()), default=0.0)
    return (fell, -(m.get("fall_time_s") or m.get("duration_s") or 0.0), ratio >= SLIP_RATIO,
            m.get("com_error_max_m") or 1e9)


def check_tunable(scenario) -> None:
    """Raise `MotionControllerError` for a scenario the grid cannot run on: the baseline runs in
    place of the scenario's stabilizer, and its DCM reference is fixed, so it cannot follow a
    `motion:` block (each grid point would be refused)."""
    if scenario.motion is not None:
        raise MotionControllerError(
            "tune runs the feet-damping baseline in place of the scenario's stabilizer, and its DCM "
            "reference is fixed: it cannot follow the scenario's motion; tune the baseline on a scenario "
            "without a motion: block")


def grid_scenarios(scenario, grid: list[dict] | None = None) -> list:
    """[(grid point, its config, its scenario)]: the scenario with the baseline of each point
    in its stabilizer's place (`compare.baseline_variant`), recording nothing."""
    out = []
    for point in grid or default_grid():
        cfg = dc.replace(copy.deepcopy(scenario.baseline), **point)
        variant = baseline_variant(scenario, cfg)
        variant.record = False
        out.append((point, cfg, variant))
    return out


def tune_baseline(scenario, out_dir: Path, grid: list[dict] | None = None, progress=False) -> dict:
    """Run the grid; write `tuning.json` and `tuning.md`; return the best config and table.
    Raises `MotionControllerError` before any work for a scenario with a motion (`check_tunable`)."""
    check_tunable(scenario)
    grid = grid or default_grid()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for old in (out / "tuning.md", out / "tuning.json"):  # an earlier grid's table
        if old.is_file() or old.is_symlink():
            old.unlink()
    keys = sorted({k for point in grid for k in point})
    rows = []
    best = None
    for point, cfg, variant in grid_scenarios(scenario, grid):
        if interrupt.requested() is not None:
            break  # SIGINT/SIGTERM: keep the table of the points done so far
        r = run(variant, None, progress=progress, controller_label="feet damping")
        m = r.metrics
        row = {**{k: point.get(k, "-") for k in keys}, "fell": m["fell"], "fall_time_s": m["fall_time_s"],
               "com_error_max_m": m["com_error_max_m"], "com_error_final_m": m["com_error_final_m"],
               "friction_ratio_max": max((c["friction_ratio_max"] for c in m["contacts"].values()),
                                         default=None),
               "omega_z_used": getattr(getattr(r.handles, "stabilizer", None), "omega_z", None),
               "gains_used": _gains(r.handles)}
        rows.append(row)
        if best is None or _score(m) < _score(best[1]):
            best = (cfg, m, row)
    if best is None or interrupt.requested() is not None:  # no table of a grid cut short
        return {"best_config": None, "best_row": None, "rows": rows}
    (out / "tuning.json").write_text(json.dumps({"scenario": scenario.name, "grid": rows,
                                                 "best": best[2]}, indent=2, default=str))
    (out / "tuning.md").write_text(tuning_markdown(scenario.name, keys, rows, best[2]))
    return {"best_config": best[0], "best_row": best[2], "rows": rows}


def _gains(handles):
    g = getattr(getattr(handles, "stabilizer", None), "gains", None)
    return None if g is None else [round(g.k_p, 3), round(g.k_i, 3), round(g.k_d, 3)]


def tuning_markdown(name, keys, rows, best_row) -> str:
    head = keys + ["ω_z used", "(k_p, k_i, k_d) used", "fell", "max CoM error (mm)", "final (mm)",
                   "max friction ratio"]
    lines = [f"# Baseline tuning grid on {name}", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    for r in rows:
        mark = " **(best)**" if r is best_row else ""
        fell = f"yes at {r['fall_time_s']:.2f} s" if r["fell"] else "no"
        cells = [str(r[k]) for k in keys] + [
            "-" if r["omega_z_used"] is None else f"{r['omega_z_used']:.2f}", str(r["gains_used"]),
            fell + mark,
            f"{1000 * r['com_error_max_m']:.1f}", f"{1000 * r['com_error_final_m']:.1f}",
            "-" if r["friction_ratio_max"] is None else f"{r['friction_ratio_max']:.3f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
