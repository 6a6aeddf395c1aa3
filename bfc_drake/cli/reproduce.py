"""`bfc-drake reproduce`: every experiment of the paper's §V on a cluster, and report.md
(`bfc_drake.batch.reproduce`)."""

from pathlib import Path

from bfc_drake.cli.common import EXIT_INTERNAL, EXIT_OK, interrupted, prepare_out_dir, refuse_record_twice
from bfc_drake.resources import SCENARIOS_DIR


def reproduce_controllers(args) -> tuple[str, ...]:
    """`--controllers` (comma-separated; default all five), in the report's column order;
    a bad list is refused with its field (exit 2)."""
    from bfc_drake.batch import reproduce
    from bfc_drake.config.errors import ScenarioError

    if args.controllers is None:
        return tuple(reproduce.CONTROLLER_LABELS)
    try:
        return reproduce.check_controllers(c.strip() for c in args.controllers.split(","))
    except ValueError as e:
        raise ScenarioError(f"{args.label}: field '--controllers': {e}") from None


def reproduce_robot(args) -> tuple[str, tuple]:
    """`--robot` (default the humanoid) and its experiments; a preset without scenario (a) in
    `scenarios/<robot>/` is refused with the field (exit 2)."""
    from bfc_drake.batch import reproduce
    from bfc_drake.config.errors import ScenarioError

    robot = args.robot or reproduce.DEFAULT_ROBOT
    try:
        return robot, reproduce.robot_experiments(robot, SCENARIOS_DIR)
    except ValueError as e:
        raise ScenarioError(f"{args.label}: field '--robot': {e}") from None


def cmd_reproduce(args) -> int:
    from bfc_drake.batch import commands as bc
    from bfc_drake.batch import reproduce, runner

    args.label = "bfc-drake reproduce"
    bc.check_batch_options(args)
    refuse_record_twice(args)
    controllers = reproduce_controllers(args)
    robot, experiments = reproduce_robot(args)
    default = Path("runs") / ("reproduce" if robot == reproduce.DEFAULT_ROBOT else f"reproduce_{robot}")
    planned_out = Path(args.out) if args.out else default
    tasks, scenarios = reproduce.plan(SCENARIOS_DIR, planned_out, args.set, args.quick,
                                      controllers=controllers, experiments=experiments)  # bad --set: exit 2
    below = [e for t in tasks for e in bc.run_entries(f"runs/{t.info['experiment']}/{t.info['controller']}")]
    out = prepare_out_dir(args, default, below=[*below, *bc.REPRODUCE_FILES])
    record = False if args.no_record else None
    with bc.start_cluster(args) as cluster:
        runs = [(scenarios[(t.info["experiment"], t.info["controller"])], t.controller_label, record)
                for t in tasks]
        planned, estimate = bc.state_plan("bfc-drake reproduce", runs, cluster, tail_s=reproduce.REPORT_S)
        report = reproduce.reproduce(out, cluster, SCENARIOS_DIR, args.set, args.quick,
                                     record, args.timeout, command=bc.command_line(),
                                     controllers=controllers, planned=planned, robot=robot)
    for c in report["claims"]:
        judged = "; ".join(f"{reproduce.CONTROLLER_LABELS[k]}: {v['verdict']}"
                           for k, v in c["judged"].items())
        print(f"{c['id']} \"{c['quote']}\": {judged}", flush=True)
    print("\n".join(runner.summary_lines(report["summary"])), flush=True)
    print(f"report: {out / 'report.md'}", flush=True)
    bc.state_outcome(args.label, estimate)
    failed = [r for r in report["runs"] if r["status"] != "done" or r["verdict"] == "error"]
    code = interrupted("the finished and the stopped runs' folders, and the report of them, are written")
    if code is not None:
        return code
    return EXIT_INTERNAL if failed else EXIT_OK
