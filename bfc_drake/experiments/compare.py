"""`compare`: the BFC and its variants, and the feet-damping baseline, on one scenario (§V.A).

The runs share everything but the stabilizer: the plant, the contacts, the pushes,
and the sensor-noise seed. `controllers` picks which (default `bfc` and
`feet_damping`, the paper's comparison): each writes its run folder (`bfc/`,
`constrained/`, `feet_damping/`, each with its recording); then overlay plots after
the paper's Fig. 3 (CoM x error) and Fig. 4 (right-foot CoP x), and the metrics side
by side in `comparison.md` and `comparison.json`.

The controllers (`CONTROLLERS`):
- `bfc`: the paper's BFC (a constrained or MPC scenario's nested `bfc` block alone);
- `regulated`: the paper's BFC with the internal forces regulated
  (`internal_forces.mode: regulated`, docs/results/internal_forces.md "Internal-force regulation");
- `constrained`: the BFC's gains wrapped in `ConstrainedBalanceForceConfig` with the QP
  fields of `scenarios/<name>_constrained.yaml` when the repository has one (its tuned
  margins), else the defaults;
- `mpc`: the BFC's gains wrapped in `HorizonBalanceForceConfig` with the horizon fields
  and the `internal_forces` block of `scenarios/<name>_mpc.yaml` when the repository has
  one, else the defaults with the internal forces regulated (the MPC's scenarios all
  regulate them);
- `feet_damping`: the scenario's tuned baseline (`scenario.baseline`).
Everything else (plant, contacts, pushes, noise, model error, any `--set`) is the
scenario's own.
"""

import copy
import json
from pathlib import Path

from bfc_drake.config.errors import DesignError
from bfc_drake.config.loading import load_scenario
from bfc_drake.config.schema import (
    BalanceForceConfig,
    ConstrainedBalanceForceConfig,
    HorizonBalanceForceConfig,
    Scenario,
)
from bfc_drake.config.validation import validate
from bfc_drake.loop import interrupt, plots
from bfc_drake.loop.simulate import run
from bfc_drake.resources import SCENARIOS_DIR

LABELS = {"bfc": "balance-force (BFC)", "regulated": "regulated BFC", "constrained": "constrained BFC",
          "mpc": "MPC BFC", "feet_damping": "feet damping (baseline)"}
WRAPPED = (ConstrainedBalanceForceConfig, HorizonBalanceForceConfig)  # a `bfc` block inside
CONTROLLERS = tuple(LABELS)
DEFAULT_CONTROLLERS = ("bfc", "feet_damping")


def _without_bfc_split_weights(variant: Scenario) -> Scenario:
    """`variant` with the default `split_weights`: the weights of the BFCs' least_norm split
    (TALOS's (b) weighs the torques), which the baseline does not read and refuses
    (`config.validation`)."""
    variant.split_weights = Scenario.__dataclass_fields__["split_weights"].default_factory()
    return variant


def baseline_variant(scenario: Scenario, config=None) -> Scenario:
    """The scenario with the feet-damping baseline (`config`, default `scenario.baseline`);
    the BFC's split weights at their default."""
    config = copy.deepcopy(scenario.baseline if config is None else config)
    baseline = _without_bfc_split_weights(copy.deepcopy(scenario))
    baseline.stabilizer = config
    if config.passivity_lambda is not None:
        baseline.torque.passivity_lambda = config.passivity_lambda
    baseline.name = f"{scenario.name}_feet_damping"
    return baseline


def _paper_name(scenario: Scenario) -> str:
    return scenario.name.removesuffix("_constrained").removesuffix("_mpc")


TUNED_BY_FILE = ("constrained", "mpc")  # the controllers tuned by a `<name>_<controller>.yaml`


def tuning_file(scenario_name: str, controller: str) -> Path | None:
    """`scenarios/<scenario_name>_<controller>.yaml`, the file a wrapped controller takes its
    tuned fields from, or None (its defaults; the paper's BFC, the regulated BFC and the
    baseline have no such file)."""
    path = SCENARIOS_DIR / f"{scenario_name}_{controller}.yaml"
    return path if controller in TUNED_BY_FILE and path.is_file() else None


def constrained_variant(scenario: Scenario, tuned_by: str | None = None) -> Scenario:
    """The scenario with the constrained BFC around its BFC (see the module docstring);
    `tuned_by`: the scenario name whose sibling file tunes it (default: the scenario's)."""
    if isinstance(scenario.stabilizer, ConstrainedBalanceForceConfig):
        return scenario
    scenario = bfc_variant(scenario)
    sibling = tuning_file(tuned_by or scenario.name, "constrained")
    if sibling is not None:
        config = copy.deepcopy(load_scenario(sibling).stabilizer)
        config.bfc = copy.deepcopy(scenario.stabilizer)
    else:
        config = ConstrainedBalanceForceConfig(bfc=copy.deepcopy(scenario.stabilizer))
    variant = copy.deepcopy(scenario)
    variant.stabilizer = config
    variant.name = f"{scenario.name}_constrained"
    return variant


def mpc_variant(scenario: Scenario, tuned_by: str | None = None) -> Scenario:
    """The scenario with the MPC BFC around its BFC (see the module docstring); `tuned_by`:
    the scenario name whose sibling file tunes it (default: the scenario's)."""
    if isinstance(scenario.stabilizer, HorizonBalanceForceConfig):
        return scenario
    paper = bfc_variant(scenario)
    variant = copy.deepcopy(paper)
    sibling = tuning_file(tuned_by or paper.name, "mpc")
    if sibling is not None:
        tuned = load_scenario(sibling)
        variant.stabilizer = copy.deepcopy(tuned.stabilizer)
        variant.internal_forces = copy.deepcopy(tuned.internal_forces)
    else:
        variant.stabilizer = HorizonBalanceForceConfig()
        variant.internal_forces.mode = "regulated"
    variant.stabilizer.bfc = copy.deepcopy(paper.stabilizer)
    if variant.motion is not None:  # the reference is the motion's
        variant.stabilizer.reference_inside_constraints = False
    variant.name = f"{paper.name}_mpc"
    return variant


def regulated_variant(scenario: Scenario) -> Scenario:
    """The scenario with the paper's BFC and `internal_forces.mode: regulated`."""
    variant = copy.deepcopy(bfc_variant(scenario))
    variant.internal_forces.mode = "regulated"
    variant.name = f"{variant.name}_regulated"
    return variant


def bfc_variant(scenario: Scenario) -> Scenario:
    """The scenario with the paper's BFC (a constrained or MPC scenario's `bfc` block)."""
    if isinstance(scenario.stabilizer, BalanceForceConfig):
        return scenario
    variant = copy.deepcopy(scenario)
    variant.stabilizer = copy.deepcopy(scenario.stabilizer.bfc)
    variant.name = _paper_name(scenario)
    return variant


# The controllers that follow a scenario's `motion:` (the others' references are static).
MOTION_CONTROLLERS = ("bfc", "regulated", "mpc")


def motion_controllers(scenario: Scenario) -> tuple[str, ...]:
    """The controllers that can follow `scenario`'s motion (all of them without one)."""
    return tuple(CONTROLLERS) if scenario.motion is None else MOTION_CONTROLLERS


class MotionControllerError(ValueError):
    """A controller asked for on a scenario with a `motion:` block that cannot follow it."""


def controller_variants(scenario: Scenario, controllers=DEFAULT_CONTROLLERS,
                        tuned_by: str | None = None) -> dict[str, Scenario]:
    """The scenario with each of `controllers`: its BFC, the constrained BFC, the tuned
    baseline (`scenario.baseline`). Each variant is validated (`config.validation.validate`:
    a `config.errors.ScenarioError` naming the variant and the field), before any run."""
    if not isinstance(scenario.stabilizer, (BalanceForceConfig, *WRAPPED)):
        raise ValueError("compare needs a scenario whose stabilizer is !BalanceForceConfig, "
                         "!ConstrainedBalanceForceConfig or !HorizonBalanceForceConfig")
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown or not controllers or len(set(controllers)) != len(controllers):
        raise ValueError(f"controllers must be distinct names from {list(CONTROLLERS)}, "
                         f"got {list(controllers)}")
    able = motion_controllers(scenario)
    static = [c for c in controllers if c not in able]
    if static:
        raise MotionControllerError(
            f"{', '.join(static)} cannot follow the scenario's motion (the constrained BFC is designed "
            f"around one equilibrium, the baseline's DCM reference is fixed); with a motion: "
            f"{', '.join(able)}")
    make = {"bfc": bfc_variant, "regulated": regulated_variant,
            "constrained": lambda s: constrained_variant(s, tuned_by),
            "mpc": lambda s: mpc_variant(s, tuned_by),
            "feet_damping": lambda s: baseline_variant(bfc_variant(s))}
    variants = {c: make[c](scenario) for c in controllers}
    for variant in variants.values():
        validate(variant, variant.name)
    return variants


def _row(m: dict) -> dict:
    contacts = m.get("contacts") or {}
    return {
        "fell": m.get("fell"),
        "fall_time_s": m.get("fall_time_s"),
        "fall_reason": m.get("fall_reason"),
        "com_error_max_m": m.get("com_error_max_m"),
        "com_error_final_m": m.get("com_error_final_m"),
        "com_settling_time_s": m.get("com_settling_time_s"),
        "friction_ratio_max": {n: c["friction_ratio_max"] for n, c in contacts.items()},
        "cop_margin_min_m": {n: c["cop_margin_min_m"] for n, c in contacts.items()},
        "lost_contact": {n: c["lost_contact"] for n, c in contacts.items()},
        "wall_time_s": m.get("wall_time_s"),
        "events": m.get("num_events"),
    }


def comparison_markdown(name: str, rows: dict) -> str:
    def fmt(v, scale=1.0, unit=""):
        if v is None:
            return "-"
        if isinstance(v, bool):
            return "yes" if v else "no"
        return f"{scale * v:.3g}{unit}"

    lines = [f"# {name}: " + " vs ".join(LABELS[k] for k in rows), "",
             "| metric | " + " | ".join(LABELS[k] for k in rows) + " |",
             "|---|" + "---|" * len(rows)]

    def line(label, get):
        lines.append(f"| {label} | " + " | ".join(get(r) for r in rows.values()) + " |")

    line("fell", lambda r: fmt(r["fell"]) + (f" at {r['fall_time_s']:.2f} s" if r["fell"] else ""))
    line("max CoM error", lambda r: fmt(r["com_error_max_m"], 1000, " mm"))
    line("final CoM error", lambda r: fmt(r["com_error_final_m"], 1000, " mm"))
    line("settling time (5 mm)", lambda r: fmt(r["com_settling_time_s"], 1, " s"))
    names = sorted({n for r in rows.values() for n in r["friction_ratio_max"]})
    for n in names:
        line(f"max friction ratio {n}", lambda r, n=n: fmt(r["friction_ratio_max"].get(n)))
    for n in names:
        line(f"min CoP margin {n}", lambda r, n=n: fmt(r["cop_margin_min_m"].get(n), 1000, " mm"))
    line("wall time", lambda r: fmt(r["wall_time_s"], 1, " s"))
    line("events (QP fallbacks, NaN guards)", lambda r: str(r["events"]))
    return "\n".join(lines) + "\n"


def compare(scenario: Scenario, out_dir: Path, progress: bool = True,
            controllers=DEFAULT_CONTROLLERS) -> dict:
    """Run the controllers; write plots, tables and their run folders into `out_dir`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # What an earlier comparison wrote here (each run folder cleans its own).
    for old in [out / "comparison.md", out / "comparison.json", out / "com_error_x.png",
                *out.glob("cop_x_*.png")]:
        if old.is_file() or old.is_symlink():
            old.unlink()
    runs = {}
    for key, variant in controller_variants(scenario, controllers).items():
        if interrupt.requested() is not None:
            break  # an interrupted run stops the comparison; its folder says so
        try:
            runs[key] = run(variant, out / key, progress=progress, controller_label=LABELS[key])
        except DesignError as e:
            if key == "feet_damping":
                e.prefix = "baseline."  # the baseline's fields are the scenario's `baseline`
            raise
    if interrupt.requested() is not None:
        return {"runs": runs, "rows": {}}  # no comparison of a run cut short
    logs = {LABELS[k]: r.log for k, r in runs.items() if r.log}
    plots.com_error_plot(logs, out / "com_error_x.png", scenario.pushes,
                         title=f"{scenario.name}: CoM position error (x), cf. Fig. 3")
    foot = "RF" if "RF" in [c.name for c in scenario.contacts] else scenario.contacts[0].name
    plots.cop_plot(logs, foot, out / f"cop_x_{foot}.png", scenario.robot.load().contacts[foot].half_size,
                   scenario.pushes)
    rows = {k: _row(r.metrics) for k, r in runs.items()}
    (out / "comparison.json").write_text(json.dumps({"scenario": scenario.name, "controllers": list(rows),
                                                     "runs": rows}, indent=2))
    (out / "comparison.md").write_text(comparison_markdown(scenario.name, rows))
    return {"runs": runs, "rows": rows}
