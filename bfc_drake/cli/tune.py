"""`bfc-drake tune`: the baseline's gain grid on a scenario (`bfc_drake.experiments.tuning`)."""

from pathlib import Path

from bfc_drake.cli.common import EXIT_OK, interrupted, load_scenario_arg, prepare_out_dir


def cmd_tune(args) -> int:
    from bfc_drake.config.command_line import refuse_set
    from bfc_drake.experiments.tuning import default_grid, tune_baseline

    scenario = load_scenario_arg(args)
    for key in sorted({k for point in default_grid() for k in point}):
        refuse_set(args.label, args.set, f"baseline.{key}", f"tune's grid sets {key} at every point")
    refuse_set(args.label, args.set, "stabilizer", "tune runs the scenario's baseline: block in its place "
                                                   "(--set baseline.<field> sets that)")
    refuse_set(args.label, args.set, "record", "tune's runs record nothing")
    check_grid(scenario, args.label)
    out = prepare_out_dir(args, Path("runs") / f"tune_{scenario.name}", below=["tuning.json"])
    result = tune_baseline(scenario, out, progress=False)
    code = interrupted("no tuning table written")
    if code is not None:
        return code
    print((out / "tuning.md").read_text(), flush=True)
    print(f"best: {result['best_row']}", flush=True)
    return EXIT_OK


def check_grid(scenario, label: str) -> None:
    """Refuse, before any work, a scenario the grid cannot run on: one with a motion (field
    `motion`: the baseline cannot follow it), or whose baseline in its stabilizer's place a
    file would be refused for (each grid point's scenario checked as a file is)."""
    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.config.validation import validate
    from bfc_drake.experiments.compare import MotionControllerError
    from bfc_drake.experiments.tuning import check_tunable, grid_scenarios

    try:
        check_tunable(scenario)
    except MotionControllerError as e:
        raise ScenarioError(f"{label}: field 'motion': {e}") from None
    for _, _, variant in grid_scenarios(scenario):
        validate(variant, label)
