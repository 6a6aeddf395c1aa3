"""`bfc-drake batch`: scenarios run as a batch on Dask (a local cluster or `--scheduler`),
and the exit code of a batch (also `bench --batch`'s)."""

import json
import time
from pathlib import Path

from bfc_drake.cli.common import (
    EXIT_INTERNAL,
    EXIT_OK,
    interrupted,
    load_scenario_arg,
    one_line,
    prepare_out_dir,
    refuse_record_twice,
    verdict,
)


def batch_exit_code(results) -> int:
    """After a batch's runs: the signal's exit code (and its line), else 1 if a run is not
    done or ended in an error, else 0."""
    from bfc_drake.batch.tasks import STATUS_DONE

    code = interrupted("the finished and the stopped runs' folders are written; the others were "
                       "cancelled (the summary says which)")
    if code is not None:
        return code
    incomplete = [r for r in results if r.status != STATUS_DONE or r.verdict == "error"]
    return EXIT_INTERNAL if incomplete else EXIT_OK


def cmd_batch(args) -> int:
    from bfc_drake.batch import commands as bc
    from bfc_drake.batch import runner
    from bfc_drake.batch.limits import check_planned_runs
    from bfc_drake.batch.tasks import ScenarioTask
    from bfc_drake.config.loading import dump_scenario

    args.label = "bfc-drake batch"
    bc.check_batch_options(args)
    refuse_record_twice(args)
    check_planned_runs(args.label, "SCENARIO", len(args.scenarios), "one per SCENARIO")
    scenarios = []
    for arg in args.scenarios:
        args.scenario = arg
        scenarios.append(load_scenario_arg(args))
    args.label = "bfc-drake batch"
    names = bc.unique_names(scenarios)
    below = [e for n in names for e in bc.run_entries(n)]
    if args.bench:
        below = [f"{where}/{e}" for where in ("serial", "batch") for e in below]
    out = prepare_out_dir(args, Path("runs") / "batch", below=[*below, "batch.json"])
    record = False if args.no_record else None

    def tasks_in(folder: Path):
        return [ScenarioTask(key=n, scenario_yaml=dump_scenario(s), out_dir=str((folder / n).resolve()),
                             record=record, wall_time_limit=args.timeout)
                for n, s in zip(names, scenarios, strict=True)]

    report = {"command": bc.command_line(), "runs": len(scenarios)}
    if args.bench:
        measured = bc.bench_batch(tasks_in, out, args, "bfc-drake batch --bench",
                                  [(s, None, record) for s in scenarios])
        results, report["bench"] = measured["batch"] or measured["serial"], measured["bench"]
    else:
        with bc.start_cluster(args) as cluster:
            _, estimate = bc.state_plan("bfc-drake batch", [(s, None, record) for s in scenarios], cluster)
            t0 = time.perf_counter()
            results = runner.run_tasks(tasks_in(out), cluster)
            report["wall_time_s"] = time.perf_counter() - t0
            report["cluster"] = cluster.describe()
    report["summary"] = runner.summarize(results)
    report["results"] = [r.to_json() for r in results]
    (out / "batch.json").write_text(json.dumps(report, indent=2))
    for r in results:  # the verdict line names the run's scenario
        print(verdict(r.metrics, r.run_dir) if r.metrics else
              f"{r.key}: {r.status.upper()} ({one_line(r.error)})", flush=True)
    print("\n".join(runner.summary_lines(report["summary"])), flush=True)
    print(f"batch: {out / 'batch.json'}", flush=True)
    if not args.bench:
        bc.state_outcome(args.label, estimate)
    return batch_exit_code(results)
