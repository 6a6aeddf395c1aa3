"""`bfc-drake bench`: time a scenario's closed loop and attribute its time
(`bfc_drake.experiments.bench`); with `--controllers`, several controllers on it, one
after the other in this process, with their ratios to the first; with `--batch N`, the
batch speed-up instead."""

import json
import sys
from pathlib import Path

from bfc_drake.cli.batch import batch_exit_code
from bfc_drake.cli.common import (
    EXIT_INTERNAL,
    EXIT_OK,
    interrupted,
    load_scenario_arg,
    one_line,
    prepare_out_dir,
)

DEFAULT_BENCH_JSON = "runs/bench/bench.json"  # under the ignored runs/, as every output
DEFAULT_PLANT_STEPS = 300
PAPER_SCENARIOS = ("a_two_feet_push", "b_four_table_push", "c_four_noncoplanar_push")
# The MPC row's figures in the closing JSON line (the report file has them all).
MPC_SUMMARY = ("solver", "count", "median", "p99", "max", "fallback_fraction", "budget_hit_fraction")


def cmd_bench(args) -> int:
    import dataclasses as dc

    from bfc_drake.config.command_line import (
        check_bench_options,
        check_cli_number,
        check_json,
        validate_with_duration,
    )
    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.experiments import bench

    check_bench_options(args)
    controllers = bench_controllers(args)
    if args.batch is not None:
        loaded = load_scenario_arg(args)
        check_cli_number(args.label, "--duration", args.duration, minimum=0.0)
        check_json(args, None)
        return _bench_batch_command(loaded, args)
    args.repeats = 1 if args.repeats is None else args.repeats
    args.plant_steps = DEFAULT_PLANT_STEPS if args.plant_steps is None else args.plant_steps
    if args.all and args.scenario is not None:
        raise ScenarioError(f"{args.scenario}: field '--all': runs the paper scenarios "
                            f"{list(PAPER_SCENARIOS)}; give a SCENARIO or --all, not both")
    names = [f"scenarios/{n}.yaml" for n in PAPER_SCENARIOS] if args.all else [args.scenario]
    runs = []  # (the file's scenario name, the controller's label or None, the scenario)
    for name in names:
        args.scenario = name
        loaded = load_scenario_arg(args)
        check_cli_number(args.label, "--duration", args.duration, minimum=0.0)
        check_cli_number(args.label, "--repeats", args.repeats, minimum=1, integer=True,
                         maximum=100_000)
        check_cli_number(args.label, "--plant-steps", args.plant_steps, minimum=1, integer=True,
                         maximum=100_000)
        for label, variant in controller_scenarios(loaded, controllers, args.label).items():
            scenario = dc.replace(variant, duration=args.duration, record=False)
            validate_with_duration(scenario, args.label)  # the duration is --duration's
            runs.append((loaded.name, label, scenario))
    json_path = check_json(args, DEFAULT_BENCH_JSON)
    reports = []
    for _, label, scenario in runs:
        report = bench.bench_scenario(scenario, args.plant_steps, args.repeats,
                                      compare_layout=args.compare_layout, breakdown=args.breakdown)
        code = interrupted("no benchmark")
        if code is not None:
            return code
        if report.get("error"):
            print(f"error: {scenario.name}: {one_line(report['error'])}", file=sys.stderr)
            return EXIT_INTERNAL
        prefix = ""
        if label is not None:
            report["controller"] = label
            prefix = f"{label}: "
        print(f"{prefix}{scenario.name}: build {report['build_time_s']:.2f} s, simulated "
              f"{report['duration_s']:.2f} s in {report['wall_time_s']:.2f} s "
              f"(RTF {report['realtime_factor']:.2f}, {report['step_ms']:.3f} ms per "
              f"{1000 * scenario.time_step:g} ms step){' FELL' if report['fell'] else ''}",
              flush=True)
        if args.breakdown:
            print("", bench.markdown(report), "", sep="\n", flush=True)
        reports.append(report)
    comparisons = {}
    if controllers is not None:
        for name in dict.fromkeys(base for base, _, _ in runs):
            group = {label: r for (base, label, _), r in zip(runs, reports, strict=True) if base == name}
            comparisons[name] = bench.compare_runs(group)
            print("", bench.comparison_markdown(comparisons[name]), "", sep="\n", flush=True)
    out = reports[0] if len(reports) == 1 and not comparisons else {"scenarios": reports}
    if comparisons:
        out["comparisons"] = comparisons
    try:
        json_path.write_text(json.dumps(out, indent=2) + "\n")
    except OSError as e:
        print(f"error: writing {json_path}: {type(e).__name__}: {e}", file=sys.stderr)
        return EXIT_INTERNAL
    summary = [_summary(r) for r in reports]
    line = summary[0] if len(summary) == 1 and not comparisons else {"scenarios": summary}
    if comparisons:
        line["comparisons"] = comparisons
    print(json.dumps({"bench": line}))
    return EXIT_OK


def _summary(report: dict) -> dict:
    """A report's figures in the closing `{"bench": ...}` line."""
    keep = ("scenario", "controller", "realtime_factor", "step_ms", "plant_step_ms", "controller_tick_ms",
            "controller_to_plant", "parts_add_up", "fell", "build_time_s", "wall_time_s",
            "duration_s", "system_ms")
    summary = {k: report[k] for k in keep if k in report}
    if "mpc_solve" in report:
        summary["mpc_solve_ms"] = {k: report["mpc_solve"][k] for k in MPC_SUMMARY}
    return summary


def bench_controllers(args) -> tuple[str, ...] | None:
    """`--controllers`' names (None without it), refused where bench would not honour them."""
    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.experiments.compare import CONTROLLERS

    if args.controllers is None:
        return None
    label = "bfc-drake bench"
    if args.batch is not None:
        raise ScenarioError(f"{label}: field '--controllers': --batch times one SCENARIO's batch "
                            "speed-up; bench --controllers compares controllers in one process")
    controllers = tuple(c.strip() for c in args.controllers.split(","))
    if any(c not in CONTROLLERS for c in controllers) or len(set(controllers)) != len(controllers):
        raise ScenarioError(f"{label}: field '--controllers': expected distinct names from "
                            f"{', '.join(CONTROLLERS)}, got {args.controllers!r}")
    return controllers


def controller_scenarios(scenario, controllers, label: str) -> dict:
    """{controller label: the scenario with it} (`experiments.compare.controller_variants`),
    or {None: the scenario} without `--controllers`."""
    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.experiments.compare import MotionControllerError, controller_variants

    if controllers is None:
        return {None: scenario}
    try:
        return controller_variants(scenario, controllers)
    except MotionControllerError as e:
        raise ScenarioError(f"{label}: field '--controllers': {e}") from None
    except ValueError:  # not a BFC scenario
        raise ScenarioError(
            f"{label}: field 'stabilizer': --controllers varies the BFC of a scenario whose stabilizer is "
            f"!BalanceForceConfig, !ConstrainedBalanceForceConfig or !HorizonBalanceForceConfig; this "
            f"one is !{type(scenario.stabilizer).__name__}") from None


def _bench_batch_command(loaded, args) -> int:
    """`bench --batch N`: N runs of the scenario, serially and on the cluster; with
    `--json`, the speed-up's report written there too."""
    import dataclasses as dc

    from bfc_drake.batch import commands as bc
    from bfc_drake.batch.tasks import ScenarioTask
    from bfc_drake.config.command_line import check_cli_number, validate_with_duration
    from bfc_drake.config.loading import dump_scenario

    check_cli_number(args.label, "--batch", args.batch, minimum=1, integer=True, maximum=1000)
    bc.check_batch_options(args)
    scenario = dc.replace(loaded, duration=args.duration, record=False)
    validate_with_duration(scenario, args.label)  # the duration is --duration's
    args.out = None
    last = f"run{args.batch - 1}"
    out = prepare_out_dir(args, Path("runs") / f"bench_batch_{scenario.name}", option="--batch",
                          below=[*bc.run_entries(f"serial/{last}"), *bc.run_entries(f"batch/{last}")])

    def tasks_in(folder: Path):
        return [ScenarioTask(key=f"{scenario.name}_{i}", scenario_yaml=dump_scenario(scenario),
                             out_dir=str((folder / f"run{i}").resolve()), record=False,
                             wall_time_limit=args.timeout) for i in range(args.batch)]

    measured = bc.bench_batch(tasks_in, out, args, "bfc-drake bench --batch",
                              [(scenario, None, False)] * args.batch)
    if args.json is not None and measured["bench"] is not None:
        try:
            Path(args.json).write_text(json.dumps({"batch_bench": measured["bench"]}, indent=2) + "\n")
        except OSError as e:
            print(f"error: writing {args.json}: {type(e).__name__}: {e}", file=sys.stderr)
            return EXIT_INTERNAL
    return batch_exit_code(measured["batch"] or measured["serial"])
