"""What the batch commands (`bfc-drake batch`, `reproduce`, `atlas`, `bench --batch`) do
besides the command line's own input and output (`bfc_drake.cli`).

Every option is checked before any work (bad input: `ScenarioError`, exit 2):
`--workers` against what this machine holds (`limits`), `--scheduler` by asking it
(`start_cluster`), the atlas's options and the `--set`s it would ignore. Once the
cluster is up, one line on stderr states the planned work (`state_plan`: runs,
simulated time, estimated wall time); `bench_batch` measures the batch speed-up.
"""

import json
import sys
import time
from pathlib import Path

from bfc_drake.config.command_line import RUN_FOLDER_ENTRIES, refuse_set
from bfc_drake.config.errors import ScenarioError
from bfc_drake.loop import interrupt


def check_batch_options(args) -> None:
    """--workers, --timeout, --scheduler, --connect-timeout: refused before any work (exit 2)."""
    from bfc_drake.batch.limits import check_workers
    from bfc_drake.batch.runner import BatchSetupError, check_scheduler_address
    from bfc_drake.config.command_line import check_cli_number

    if args.workers is not None:
        if args.scheduler is not None:
            raise ScenarioError(f"{args.label}: field '--workers': sizes the local cluster; with "
                                "--scheduler the workers are that cluster's own")
        check_workers(args.label, args.workers)
    if args.timeout is not None:
        check_cli_number(args.label, "--timeout", args.timeout, minimum=0.0)
    if args.scheduler is not None:
        try:
            check_scheduler_address(args.scheduler)
        except BatchSetupError as e:
            raise ScenarioError(f"{args.label}: field '--scheduler': {e}") from None
    if args.connect_timeout is not None:
        if args.scheduler is None:
            raise ScenarioError(f"{args.label}: field '--connect-timeout': applies with --scheduler only "
                                "(a local cluster is started, not reached)")
        check_cli_number(args.label, "--connect-timeout", args.connect_timeout, minimum=0.0,
                         maximum=3600.0)


def start_cluster(args):
    """The started cluster of --workers / --scheduler; an unreachable scheduler, or not
    a Dask scheduler at that address, is bad input."""
    from bfc_drake.batch.runner import CONNECT_TIMEOUT_S, BatchCluster, BatchSetupError

    timeout = CONNECT_TIMEOUT_S if args.connect_timeout is None else args.connect_timeout
    cluster = BatchCluster(workers=args.workers, scheduler=args.scheduler, connect_timeout=timeout)
    try:
        cluster.start()
    except BatchSetupError as e:
        if args.scheduler is None:
            raise RuntimeError(f"local cluster: {e}") from None
        raise ScenarioError(f"{args.label}: field '--scheduler': {e}") from None
    print(f"cluster: {cluster.describe()} (started in {cluster.start_time_s:.1f} s)", file=sys.stderr,
          flush=True)
    return cluster


def state_plan(command: str, runs, cluster, at_most: bool = False, tail_s: float = 0.0):
    """The planned work and its estimated wall time, one line on stderr; returns (the line,
    the `estimates.BatchEstimate`).

    `runs`: (scenario, controller label or None, record or None) per run, in the order they
    are submitted; `cluster`: the started `runner.BatchCluster`, or a number of workers (the
    serial half of `bench_batch`: 1); `tail_s`: what the command does after the runs
    (`estimates`)."""
    from bfc_drake.batch.estimates import CostModel, command_elapsed_s, estimate
    from bfc_drake.batch.limits import available_cores, plan_line

    if isinstance(cluster, int):
        workers, cores = cluster, None
    else:
        workers, cores = cluster.n_workers, (available_cores() if cluster.is_local else None)
    model = CostModel()
    costs = [model.run_cost(s, controller, record) for s, controller, record in runs]
    planned = estimate(costs, workers, command_elapsed_s(), tail_s, cores)
    line = plan_line(command, [s.duration for s, _, _ in runs], workers, at_most, planned)
    print(line, file=sys.stderr, flush=True)
    return line, planned


def state_outcome(command: str, planned) -> None:
    """The command's wall time so far against its estimate (`state_plan`'s), on stderr."""
    from bfc_drake.batch.estimates import clock, command_elapsed_s

    if planned is None or not planned.total_s > 0:
        return
    took = command_elapsed_s()
    print(f"{command}: {clock(took)} in all, estimated {clock(planned.total_s)} "
          f"({100 * (took / planned.total_s - 1):+.0f} %)", file=sys.stderr, flush=True)


def command_line(argv=None) -> str:
    return "bfc-drake " + " ".join(sys.argv[1:] if argv is None else argv)


def run_entries(folder: str) -> list[str]:
    """What a run writes under `folder`, relative to the command's --out (path checks)."""
    return [f"{folder}/{e}" for e in RUN_FOLDER_ENTRIES]


def bench_batch(tasks_in, out: Path, args, command: str, runs) -> dict:
    """The same runs serially in this process, then on the cluster: the speed-up, and
    whether their metrics agree (wall-time fields excluded)."""
    import os

    from bfc_drake.batch import runner
    from bfc_drake.batch.limits import available_cores
    from bfc_drake.batch.tasks import metrics_differences
    from bfc_drake.loop import simulate  # noqa: F401 - imported before the serial clock starts

    state_plan(f"{command}, serially", runs, 1)
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    serial = runner.run_serially(tasks_in(out / "serial"), desc="serial")
    serial_wall = time.perf_counter() - t0
    if interrupt.requested() is not None:
        return {"serial": serial, "batch": [], "bench": None}
    with start_cluster(args) as cluster:
        state_plan(f"{command}, on the cluster", runs, cluster)
        t0 = time.perf_counter()
        batch = runner.run_tasks(tasks_in(out / "batch"), cluster, desc="batch")
        batch_wall = time.perf_counter() - t0
        describe, start_s, workers = cluster.describe(), cluster.start_time_s, cluster.n_workers
    differences = {}
    for a, b in zip(serial, batch, strict=True):
        d = (metrics_differences(a.metrics, b.metrics) if a.metrics and b.metrics
             else [f"status {a.status} / {b.status}"])
        if d:
            differences[a.key] = d[:20]
    bench = {
        "runs": len(serial), "workers": workers, "cluster": describe, "cluster_start_s": start_s,
        "serial_wall_s": serial_wall, "batch_wall_s": batch_wall,
        "speedup": serial_wall / batch_wall if batch_wall > 0 else None,
        "load_average_before": list(load_before), "load_average_after": list(os.getloadavg()),
        "cores": available_cores(),
        "identical_metrics": not differences, "differences": differences,
    }
    print(f"bench: {len(serial)} runs: serial {serial_wall:.1f} s, batch {batch_wall:.1f} s on "
          f"{describe}: speed-up {bench['speedup']:.2f}x; metrics "
          f"{'identical' if not differences else 'DIFFER: ' + ', '.join(differences)}; load average "
          f"{load_before[0]:.2f} before, {bench['load_average_after'][0]:.2f} after", flush=True)
    print(json.dumps({"batch_bench": bench}), flush=True)
    return {"serial": serial, "batch": batch, "bench": bench}


def unique_names(scenarios) -> list[str]:
    seen, names = {}, []
    for s in scenarios:
        seen[s.name] = seen.get(s.name, 0) + 1
        names.append(s.name if seen[s.name] == 1 else f"{s.name}_{seen[s.name]}")
    return names


REPRODUCE_FILES = ("fig5_com_error_stiffness_rigid_feet_damping.png", "report.json")  # the longest names


ATLAS_FILES = ("atlas_heatmap.png", "atlas.json")
LONGEST_MAGNITUDE = "9" * 23  # no float's exact text (`atlas.exact`) is longer
ATLAS_DEFAULTS = {"directions": 8, "resolution": 10.0, "criterion": "stood"}  # the parser's None
# What `atlas --render` would ignore: (args attribute, its name on the command line).
RENDER_IGNORES = (("scenario", "SCENARIO"), ("controllers", "--controllers"), ("directions", "--directions"),
                  ("stiffness_errors", "--stiffness-errors"), ("resolution", "--resolution"),
                  ("max_push", "--max-push"), ("duration", "--duration"), ("criterion", "--criterion"),
                  ("set", "--set"), ("workers", "--workers"), ("scheduler", "--scheduler"),
                  ("timeout", "--timeout"), ("connect_timeout", "--connect-timeout"), ("resume", "--resume"))


def check_render_options(args) -> None:
    """`atlas --render`: the options of a run, which it would ignore, refused (exit 2)."""
    given = [name for attr, name in RENDER_IGNORES if getattr(args, attr, None) not in (None, [])]
    if given:
        raise ScenarioError(f"{args.label}: field '--render': re-renders an existing atlas.json and "
                            f"runs nothing; {', '.join(given)} would be ignored")


def check_atlas_options(args) -> None:
    """The atlas's own options (`ATLAS_DEFAULTS` filled in), and the `--set`s it would ignore
    (it sets those fields)."""
    from bfc_drake.config.command_line import check_cli_number

    for attr, default in ATLAS_DEFAULTS.items():
        if getattr(args, attr) is None:
            setattr(args, attr, default)

    check_cli_number(args.label, "--directions", args.directions, minimum=1, integer=True, maximum=360)
    check_cli_number(args.label, "--resolution", args.resolution, minimum=0.0)
    if args.max_push is not None:
        check_cli_number(args.label, "--max-push", args.max_push, minimum=0.0, maximum=1e5)
    if args.duration is not None:
        check_cli_number(args.label, "--duration", args.duration, minimum=0.0)
    for e in args.stiffness_errors or []:
        if not -1.0 < e < 1.0:
            raise ScenarioError(f"{args.label}: field '--stiffness-errors': each must lie in (-1, 1), "
                                f"got {e}")
    refuse_set(args.label, args.set, "pushes[*].force",
               "the atlas sets every push's force (magnitude bisected up to --max-push, per direction)")
    refuse_set(args.label, args.set, "record", "the atlas's probes record nothing")
    if args.duration is not None:
        refuse_set(args.label, args.set, "duration", "the run's duration is --duration's; give one of them")
    if args.stiffness_errors is not None:
        refuse_set(args.label, args.set, "model_error.stiffness",
                   "each cell's stiffness error is one of --stiffness-errors; give one of them")


