"""`bfc-drake reproduce`: every experiment of the paper's §V as one batch, and its report.

The experiments (`EXPERIMENTS`): scenario (a) on the soft pads and on near-rigid pads, each
with the controller's stiffness 20 %, 50 % and 70 % low (Fig. 5), (b) and (c). Each runs with
the paper's BFC and the feet-damping baseline; those on the soft pads and (b), (c) with the
regulated and the MPC BFC too, and with the constrained BFC where a
`<scenario>_constrained.yaml` exists next to it (as before the regulated and MPC columns).
Each controller is `compare.controller_variants` of the experiment's BFC scenario, so that
the runs share the plant, the pushes, the noise, the model error and the caller's `--set`s.
The wrapped controllers take their tuned fields from the sibling files of the
experiment's `tuning` scenario (`<tuning>_constrained.yaml`, `<tuning>_mpc.yaml`: the
stiffness variants of (a) use (a)'s); without a sibling the MPC BFC runs with the defaults
of `HorizonBalanceForceConfig`, which the report says. `controllers` (`--controllers`)
keeps a subset. `--quick` runs each for `QUICK_DURATION_S` (the first push of every scenario, at
0.5 s, is kept; the second push of (b) and (c), at 2.5 s, then falls outside the run).

On another robot (`--robot`, `robot_experiments`) the experiments are those of its folder
`scenarios/<robot>/`: each of `EXPERIMENTS` whose file it has, the stiffness variants of (a)
as its (a) with their model error; the others are listed in the report as not on that robot.

The output folder gets `runs/<experiment>/<controller>/` (each a run folder),
the figures (PNG, counterparts of Figs. 3–8), `report.md` and `report.json`: the
plan's size, the claims of §V with our numbers and verdicts (`claims.py`), Table II
beside ours, what tunes each controller, the runs' headline metrics with links to their
folders and recordings, and the batch's summary (failed, timed-out and lost tasks
listed).
"""

import dataclasses as dc
import datetime
import json
import time
from pathlib import Path

import numpy as np

from bfc_drake.batch import claims as claims_mod
from bfc_drake.batch.limits import plan_line
from bfc_drake.batch.runner import run_tasks, summarize
from bfc_drake.batch.tasks import STATUS_DONE, ScenarioTask

QUICK_DURATION_S = 1.5
REPORT_S = 4.0  # the figures and the report after the runs (measured 3-5 s, --quick)
SCENARIO_A = "a_two_feet_push"  # (a): its tuned variants are those of its stiffness variants too


@dc.dataclass(frozen=True)
class Experiment:
    """One experiment of §V: a scenario file of `scenarios/`, the overrides that make it
    (before the caller's), what it stands for, the controllers run on it (the constrained
    BFC only where `scenario` has a `_constrained.yaml` and there are no overrides), and
    the scenario whose `_constrained.yaml` / `_mpc.yaml` siblings tune its wrapped
    controllers (`tuning`, default `scenario`)."""

    key: str
    scenario: str
    title: str
    overrides: tuple[str, ...] = ()
    tuning: str | None = None
    controllers: tuple[str, ...] = claims_mod.CONTROLLERS

    @property
    def tuned_by(self) -> str:
        return self.tuning or self.scenario


# The near-rigid pads check the baseline where it is known to work (claim A3) against the
# paper's BFC; no claim judges a BFC variant there, so neither variant runs on them.
NEAR_RIGID = (claims_mod.BFC, claims_mod.BASELINE)
EXPERIMENTS = (
    Experiment("a", SCENARIO_A, "(a) two feet, soft pads, 250 N push (Figs. 3-4)"),
    Experiment("a_k50", "a_two_feet_push_k50", "(a), controller stiffness -50 % (Fig. 5)", tuning=SCENARIO_A),
    Experiment("a_k70", "a_two_feet_push_k70", "(a), controller stiffness -70 % (Fig. 5)", tuning=SCENARIO_A),
    Experiment("a_rigid", "a_two_feet_push_rigid", "(a) on near-rigid pads, k = 1e6 N/m",
               controllers=NEAR_RIGID),
    Experiment("a_rigid_k50", "a_two_feet_push_rigid", "(a) on near-rigid pads, controller stiffness -50 %",
               ("model_error.stiffness=0.5", "name=a_two_feet_push_rigid_k50"), controllers=NEAR_RIGID),
    Experiment("a_rigid_k70", "a_two_feet_push_rigid", "(a) on near-rigid pads, controller stiffness -70 %",
               ("model_error.stiffness=0.7", "name=a_two_feet_push_rigid_k70"), controllers=NEAR_RIGID),
    Experiment("b", "b_four_table_push", "(b) hands on a table, 5 deg bias, 200 + 250 N (Figs. 6-7)"),
    Experiment("c", "c_four_noncoplanar_push", "(c) hand on a 45 deg panel, 200 + 250 N (Figs. 6, 8)"),
)
# The stiffness variants of (a) (Fig. 5): on a robot without a file of its own for one, its (a)
# with this stiffness error (the humanoid's files differ from (a)'s by it alone).
STIFFNESS_VARIANTS = {"a_k50": 0.5, "a_k70": 0.7}
DEFAULT_ROBOT = "humanoid"  # the model of the top-level scenario files


def robot_experiments(robot: str, scenarios_dir: Path) -> tuple[Experiment, ...]:
    """`EXPERIMENTS` on preset `robot`: the humanoid's (`DEFAULT_ROBOT`) as they are; another
    robot's from `scenarios_dir/<robot>/`, each experiment whose scenario file is there
    (named `<robot>/<file>`, tuned by that folder's siblings) and each stiffness variant of (a)
    (`STIFFNESS_VARIANTS`) as the folder's (a) with its model error. ValueError for a robot
    without a folder or without (a) in it."""
    if robot == DEFAULT_ROBOT:
        return EXPERIMENTS
    folder = scenarios_dir / robot
    if not (folder / f"{SCENARIO_A}.yaml").is_file():
        raise ValueError(f"no scenario (a) for robot '{robot}' ({folder / SCENARIO_A}.yaml)")
    experiments = []
    for exp in EXPERIMENTS:
        if (folder / f"{exp.scenario}.yaml").is_file():
            experiments.append(dc.replace(exp, scenario=f"{robot}/{exp.scenario}",
                                          tuning=f"{robot}/{exp.tuned_by}"))
        elif exp.key in STIFFNESS_VARIANTS:
            error = STIFFNESS_VARIANTS[exp.key]
            experiments.append(dc.replace(
                exp, scenario=f"{robot}/{SCENARIO_A}", tuning=f"{robot}/{SCENARIO_A}",
                overrides=(f"model_error.stiffness={error}", f"name={robot}_{exp.scenario}")))
    return tuple(experiments)


# compare.LABELS, in the report's column order (claims.CONTROLLERS).
CONTROLLER_LABELS = {
    claims_mod.BFC: "balance-force (BFC)",
    claims_mod.REGULATED: "regulated BFC",
    claims_mod.CONSTRAINED: "constrained BFC",
    claims_mod.MPC: "MPC BFC",
    claims_mod.BASELINE: "feet damping (baseline)",
}
CONTROLLER_DESCRIPTIONS = {
    claims_mod.BFC: "the paper's, as the experiment's scenario file gives it",
    claims_mod.REGULATED: "the paper's BFC with `internal_forces.mode: regulated` "
                          "(`compare.regulated_variant`)",
    claims_mod.CONSTRAINED: "the BFC's gains inside the QP fields of `<scenario>_constrained.yaml` "
                            "(`compare.constrained_variant`); run only where the experiment's own "
                            "scenario has one",
    claims_mod.MPC: "the BFC's gains inside the horizon fields and the `internal_forces` block of "
                    "`<scenario>_mpc.yaml` (`compare.mpc_variant`); without one, the defaults of "
                    "`HorizonBalanceForceConfig` with the internal forces regulated",
    claims_mod.BASELINE: "the scenario's tuned `baseline:` (`compare.baseline_variant`)",
}


def check_controllers(controllers) -> tuple[str, ...]:
    """`controllers` in the report's column order; ValueError unless distinct names of
    `claims.CONTROLLERS`, at least one."""
    controllers = tuple(controllers)
    unknown = [c for c in controllers if c not in claims_mod.CONTROLLERS]
    if unknown or not controllers or len(set(controllers)) != len(controllers):
        raise ValueError(f"must be distinct names from {', '.join(claims_mod.CONTROLLERS)}, "
                         f"got {','.join(controllers) or 'none'}")
    return tuple(c for c in claims_mod.CONTROLLERS if c in controllers)


def experiment_controllers(exp: Experiment, controllers=claims_mod.CONTROLLERS) -> tuple[str, ...]:
    """The controllers of `controllers` that run on `exp` (`Experiment`)."""
    from bfc_drake.experiments.compare import tuning_file

    has_constrained = tuning_file(exp.scenario, claims_mod.CONSTRAINED) is not None and not exp.overrides
    return tuple(c for c in check_controllers(controllers) if c in exp.controllers
                 and (c != claims_mod.CONSTRAINED or has_constrained))


def experiment_variants(exp: Experiment, bfc, controllers) -> dict:
    """{controller: Scenario}: `compare.controller_variants` of the experiment's BFC
    scenario `bfc`, the wrapped ones tuned by `exp.tuned_by`'s sibling files."""
    from bfc_drake.experiments.compare import controller_variants

    return controller_variants(bfc, controllers, tuned_by=exp.tuned_by)


def plan(scenarios_dir: Path, out: Path, overrides=(), quick=False, record=None,
         timeout=None, controllers=claims_mod.CONTROLLERS,
         experiments=EXPERIMENTS) -> tuple[list[ScenarioTask], dict]:
    """The batch's tasks and the loaded scenarios ({(experiment, controller): Scenario}).

    Every scenario is loaded and validated here, before any run (a bad `--set` is
    refused with its field). The quick duration comes first, so a `--set duration=`
    of the caller wins. Each task's `info` has its experiment, its controller and the
    file its tuned fields come from (`tuning`: a file name, or None for the defaults
    of a wrapped controller without one, or for a controller tuned by no file).
    """
    from bfc_drake.config.loading import dump_scenario, load_scenario
    from bfc_drake.experiments.compare import tuning_file

    overrides = ([f"duration={QUICK_DURATION_S}"] if quick else []) + list(overrides)
    scenarios, tasks = {}, []
    for exp in experiments:
        bfc = load_scenario(scenarios_dir / f"{exp.scenario}.yaml", list(exp.overrides) + overrides)
        variants = experiment_variants(exp, bfc, experiment_controllers(exp, controllers))
        for controller, scenario in variants.items():
            scenarios[(exp.key, controller)] = scenario
            tuned = tuning_file(exp.tuned_by, controller)
            tasks.append(ScenarioTask(
                key=f"{exp.key}/{controller}", scenario_yaml=dump_scenario(scenario),
                out_dir=str((out / "runs" / exp.key / controller).resolve()), record=record,
                controller_label=CONTROLLER_LABELS[controller], wall_time_limit=timeout,
                info={"experiment": exp.key, "controller": controller,
                      "tuning": tuned.name if tuned else None}))
    return tasks, scenarios


def tuning_table(tasks) -> dict:
    """{controller: {experiment: file or None}} of the wrapped controllers in `tasks`."""
    from bfc_drake.experiments.compare import TUNED_BY_FILE

    table = {}
    for t in tasks:
        if t.info["controller"] in TUNED_BY_FILE:
            table.setdefault(t.info["controller"], {})[t.info["experiment"]] = t.info.get("tuning")
    return table


def _load_log(run_dir):
    path = Path(run_dir) / "log.npz" if run_dir else None
    if path is None or not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in ("t", "com_error", "cop", "contact_names") if k in data}


def _figures(out: Path, logs: dict, scenarios: dict) -> list[dict]:
    """The counterparts of Figs. 3–8 from the runs' logs; each {file, caption}."""
    from bfc_drake.loop import plots

    figures = []

    def overlay(exp, controllers=tuple(CONTROLLER_LABELS)):
        return {CONTROLLER_LABELS[c]: logs[(exp, c)] for c in controllers if logs.get((exp, c))}

    def pushes(exp):
        s = scenarios.get((exp, claims_mod.BFC))
        return s.pushes if s else ()

    def com(name, runs, exp, caption):
        if runs:
            plots.com_error_plot(runs, out / name, pushes(exp), title=caption)
            figures.append({"file": name, "caption": caption})

    def cop(name, runs, exp, contact, caption):
        if any(contact in np.asarray(log["contact_names"]).tolist() for log in runs.values()):
            scenario = next(s for (e, _), s in scenarios.items() if e == exp)  # the runs' robot
            half_size = scenario.robot.load().contacts[contact].half_size
            plots.cop_plot(runs, contact, out / name, half_size, pushes(exp))
            figures.append({"file": name, "caption": caption})

    com("fig3_com_error_a.png", overlay("a"), "a", "(a) CoM x error, the BFCs vs baseline (cf. Fig. 3)")
    com("fig3_com_error_a_rigid.png", overlay("a_rigid"), "a_rigid",
        "(a) on near-rigid pads: CoM x error, the BFCs vs baseline")
    cop("fig4_cop_x_RF_a.png", overlay("a"), "a", "RF",
        "(a) right-foot CoP x, the BFCs vs baseline (cf. Fig. 4)")
    for controller in (claims_mod.BFC, claims_mod.REGULATED, claims_mod.MPC):
        variants = {f"stiffness {label}": logs[(e, controller)]
                    for e, label in (("a", "-20 %"), ("a_k50", "-50 %"), ("a_k70", "-70 %"))
                    if logs.get((e, controller))}
        name = "" if controller == claims_mod.BFC else f"_{controller}"  # the BFC's: the name it had
        com(f"fig5_com_error_stiffness{name}.png", variants, "a",
            f"(a) CoM x error, {CONTROLLER_LABELS[controller]}, controller stiffness -20/-50/-70 % "
            "(cf. Fig. 5)")
    for controller in NEAR_RIGID:
        rigid = {f"stiffness {label}": logs[(e, controller)]
                 for e, label in (("a_rigid", "-20 %"), ("a_rigid_k50", "-50 %"), ("a_rigid_k70", "-70 %"))
                 if logs.get((e, controller))}
        com(f"fig5_com_error_stiffness_rigid_{controller}.png", rigid, "a_rigid",
            f"(a) on near-rigid pads, {CONTROLLER_LABELS[controller]}, controller stiffness -20/-50/-70 %")
    for exp in ("b", "c"):
        com(f"fig6_com_error_{exp}.png", overlay(exp), exp, f"({exp}) CoM x error (cf. Fig. 6)")
    for exp, contact, fig in (("b", "RF", 7), ("b", "LH", 7), ("c", "RF", 8), ("c", "RH", 8)):
        cop(f"fig{fig}_cop_x_{contact}_{exp}.png", overlay(exp), exp, contact,
            f"({exp}) {contact} CoP x (cf. Fig. {fig})")
    return figures


def _run_row(result, out: Path) -> dict:
    m = result.metrics or {}
    contacts = m.get("contacts") or {}
    run_dir = Path(result.run_dir) if result.run_dir else None

    def rel(p):
        return str(p.relative_to(out.resolve())) if p.is_relative_to(out.resolve()) else str(p)

    recording = run_dir / "recording.html" if run_dir else None
    return {
        "key": result.key,
        "experiment": result.info.get("experiment"),
        "controller": result.info.get("controller"),
        "status": result.status,
        "verdict": result.verdict,
        "error": result.error,
        "fall_time_s": m.get("fall_time_s"),
        "duration_s": m.get("duration_s"),
        "com_error_max_m": m.get("com_error_max_m"),
        "com_error_final_m": m.get("com_error_final_m"),
        "com_settling_time_s": m.get("com_settling_time_s"),
        "friction_ratio_max": {n: c.get("friction_ratio_max") for n, c in contacts.items()},
        "cop_margin_min_m": {n: c.get("cop_margin_min_m") for n, c in contacts.items()},
        "run_dir": rel(run_dir) if run_dir else None,
        "recording": rel(recording) if recording is not None and recording.is_file() else None,
        "wall_time_s": m.get("wall_time_s"),
    }


def reproduce(out: Path, cluster, scenarios_dir: Path, overrides=(), quick=False, record=None,
              timeout=None, progress=True, command: str = "", controllers=claims_mod.CONTROLLERS,
              planned: str | None = None, robot: str = DEFAULT_ROBOT) -> dict:
    """Run every experiment on `cluster` (a started `runner.BatchCluster`); write the report.
    `planned`: the plan's line as the command stated it (`commands.state_plan`), for the
    report; None: the runs and their simulated time alone. `robot`: the preset whose
    experiments run (`robot_experiments`)."""
    out = Path(out)
    controllers = check_controllers(controllers)
    experiments = robot_experiments(robot, scenarios_dir)
    tasks, scenarios = plan(scenarios_dir, out, overrides, quick, record, timeout, controllers,
                            experiments)
    if planned is None:
        planned = plan_line("bfc-drake reproduce", [s.duration for s in scenarios.values()],
                            cluster.n_workers)
    for old in [out / "report.md", out / "report.json", *out.glob("fig*.png")]:
        if old.is_file():
            old.unlink()
    t0 = time.perf_counter()
    results = run_tasks(tasks, cluster, progress=progress, desc="reproduce")
    wall = time.perf_counter() - t0
    logs, facts = {}, {}
    for r in results:
        key = (r.info["experiment"], r.info["controller"])
        if r.status != STATUS_DONE or r.verdict in ("error", "interrupted", "timed_out"):
            continue  # not judged: "not measured"
        logs[key] = _load_log(r.run_dir)
        facts[key] = claims_mod.facts_from_log(r.metrics, logs[key], scenarios[key].pushes)
    claims = claims_mod.evaluate_claims(facts, planned=scenarios.keys())
    report = {
        "title": "Hamze et al. 2022, §V, reproduced on Drake"
                 + ("" if robot == DEFAULT_ROBOT else f", on the robot {robot}"),
        "robot": robot,
        "command": command,
        "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
        "quick": bool(quick),
        "durations_s": sorted({s.duration for s in scenarios.values()}),
        "cluster": cluster.describe(),
        "plan": planned,
        "batch_wall_time_s": wall,
        "experiments": [dc.asdict(e) for e in experiments],
        "not_on_robot": [e.key for e in EXPERIMENTS if e.key not in {x.key for x in experiments}],
        "controllers": list(controllers),
        "tuning": tuning_table(tasks),
        "criteria": {
            "friction_ratio_paper_a": claims_mod.FRICTION_RATIO_PAPER_A,
            "table_ii_relative_tolerance": claims_mod.TABLE_II_RELATIVE_TOLERANCE,
            "slip_final_max_m": claims_mod.SLIP_FINAL_MAX_M,
            "struggle_before_push_m": claims_mod.STRUGGLE_BEFORE_PUSH_M,
        },
        "claims": claims,
        "table_ii": claims_mod.table_ii_rows(facts, controllers),
        "runs": [_run_row(r, out) for r in results],
        "figures": _figures(out, logs, scenarios),
        "summary": summarize(results),
    }
    (out / "report.json").write_text(json.dumps(report, indent=2))
    (out / "report.md").write_text(report_markdown(report))
    return report


def _mm(x) -> str:
    return "-" if x is None else f"{1000 * x:.1f}"


def _ratio(x) -> str:
    return "-" if x is None else f"{x:.2f}"


def _claim_cells(claim: dict, columns) -> tuple[str, list[str]]:
    """The claim's criterion (with why a column is "–") and its cells, one per column."""
    cells, why = [], []
    for col in columns:
        j = claim["judged"].get(col)
        reason = claim.get("not_judged", {}).get(col)
        if j is not None:
            cells.append(f"**{j['verdict']}**: {j['value']}")
        elif reason is not None:
            cells.append("–")
            why.append(f"{CONTROLLER_LABELS[col]}: {reason}")
        else:
            cells.append("")
    criterion = claim["criterion"] + (f" (–: {'; '.join(why)})" if why else "")
    return criterion, cells


def _tuning_lines(report: dict) -> list[str]:
    """What each controller of the report is, and which file tunes it on each experiment."""
    lines = ["## The controllers", ""]
    for c in report.get("controllers", CONTROLLER_LABELS):
        line = f"- **{CONTROLLER_LABELS[c]}**: {CONTROLLER_DESCRIPTIONS[c]}"
        by_file = {}
        for exp, file in report.get("tuning", {}).get(c, {}).items():
            by_file.setdefault(file, []).append(exp)
        if by_file:
            line += ". In this batch: " + "; ".join(
                (f"`{file}`" if file else f"no `<scenario>_{c}.yaml`: **the defaults**")
                + " on " + ", ".join(f"({e})" for e in exps) for file, exps in by_file.items())
        lines.append(line + ".")
    return lines + [""]


def report_markdown(report: dict) -> str:
    """report.json as Markdown."""
    columns = [c for c in CONTROLLER_LABELS if c in report.get("controllers", CONTROLLER_LABELS)]
    lines = [f"# {report['title']}", "",
             f"`{report['command']}` ({report['date_utc']} UTC; {report['cluster']}; batch wall "
             f"{report['batch_wall_time_s']:.0f} s; run durations {report['durations_s']} s"
             + ("; **quick: shortened runs, the verdicts are not the paper's experiment**" if report["quick"]
                else "") + ")", ""]
    if report.get("plan"):
        lines += [f"Plan: {report['plan']}.", ""]
    if report.get("robot", DEFAULT_ROBOT) != DEFAULT_ROBOT:
        missing = ", ".join(f"({k})" for k in report.get("not_on_robot", ())) or "none"
        lines += [f"Robot: the preset `{report['robot']}`, its scenarios `scenarios/{report['robot']}/` "
                  "(their pushes at the humanoid's fraction of the capture-point limit). The paper's "
                  "numbers (Table II, the friction ratio of (a)) are the paper's robot's. "
                  f"Experiments without a file for this robot, not run: {missing}.", ""]
    lines += ["## Claims of §V", "",
              "Each claim is judged by the criterion beside it, computed from the runs' metrics "
              "(`bfc_drake/batch/claims.py`). Claims about the paper's controller are judged by the same "
              "criterion on the paper's BFC and on each of its variants (regulated, constrained, MPC) "
              "that has the runs it needs; \"–\": no such run in the batch (why: in the criterion). "
              "Claims about the baseline are judged on the baseline.", "",
              "| # | § | claim | criterion | " + " | ".join(CONTROLLER_LABELS[c] for c in columns) + " |",
              "|---|---|---|---|" + "---|" * len(columns)]
    for c in report["claims"]:
        criterion, cells = _claim_cells(c, columns)
        lines.append(f"| {c['id']} | {c['section']} | \"{c['quote']}\" | {criterion} | "
                     + " | ".join(cells) + " |")
    counts = {}
    for c in report["claims"]:
        for j in c["judged"].values():
            counts[j["verdict"]] = counts.get(j["verdict"], 0) + 1
    lines += ["", "Verdicts: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())), "",
              "## Table II: max friction ratio per contact", "",
              f"Within ±{100 * report['criteria']['table_ii_relative_tolerance']:g} % of the paper's "
              "value: ✓.", "",
              "| scenario | contact | paper | "
              + " | ".join(CONTROLLER_LABELS[c] for c in columns) + " |",
              "|---|---|---|" + "---|" * len(columns)]
    for row in report["table_ii"]:
        cells = [_ratio(row.get(c)) + (" ✓" if row.get(f"{c}_within") else "") for c in columns]
        lines.append(f"| ({row['scenario']}) | {row['contact']} | {row['paper']} | "
                     + " | ".join(cells) + " |")
    lines += [""] + _tuning_lines(report) + ["## Figures", ""]
    for f in report["figures"]:
        lines += [f"![{f['caption']}]({f['file']})", "", f"*{f['caption']}*", ""]
    lines += ["## Runs", "",
              "| run | controller | verdict | max CoM error (mm) | final (mm) | max friction ratio | "
              "min CoP margin (mm) | folder | recording |", "|---|---|---|---|---|---|---|---|---|"]
    for r in report["runs"]:
        verdict = r["verdict"] + (f" at {r['fall_time_s']:.2f} s" if r["fall_time_s"] is not None else "")
        fr = ", ".join(f"{n} {_ratio(v)}" for n, v in r["friction_ratio_max"].items())
        cop = ", ".join(f"{n} {_mm(v)}" for n, v in r["cop_margin_min_m"].items())
        folder = f"[{r['run_dir']}]({r['run_dir']})" if r["run_dir"] else "-"
        rec = f"[recording]({r['recording']})" if r["recording"] else "-"
        lines.append(f"| {r['experiment']} | {CONTROLLER_LABELS.get(r['controller'], r['controller'])} | "
                     f"{verdict} | {_mm(r['com_error_max_m'])} | {_mm(r['com_error_final_m'])} | {fr} | "
                     f"{cop} | {folder} | {rec} |")
    s = report["summary"]
    lines += ["", "## Batch", "", f"{s['tasks']} runs: "
              + ", ".join(f"{v} {k}" for k, v in sorted(s["by_verdict"].items())) + "."]
    failed = [p for p in s["not_stood"] if p["status"] != STATUS_DONE or p["verdict"] == "error"]
    for p in failed:
        lines.append(f"- {p['key']}: {p['status']}, {p['verdict']}: {p['error']}")
    return "\n".join(lines) + "\n"
