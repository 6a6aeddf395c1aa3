"""The command line's arguments: `make_parser`, one subparser per command, each calling
its command module's `cmd_*` (`args.func`). A bad argument is one line on stderr and
exit 2 (docs/command_line.md, "Exit codes")."""

import argparse
import re
import sys

from bfc_drake.cli.atlas import cmd_atlas
from bfc_drake.cli.batch import cmd_batch
from bfc_drake.cli.bench import DEFAULT_BENCH_JSON, PAPER_SCENARIOS, cmd_bench
from bfc_drake.cli.common import EXIT_BAD_INPUT, one_line
from bfc_drake.cli.compare import cmd_compare
from bfc_drake.cli.reproduce import cmd_reproduce
from bfc_drake.cli.robots import cmd_robots
from bfc_drake.cli.run import CAMERA_VIEWS, DEFAULT_CAMERA, cmd_run
from bfc_drake.cli.tune import cmd_tune
from bfc_drake.resources import DEFAULT_SCENARIO, SCENARIOS_DIR, preset_names


class _Parser(argparse.ArgumentParser):
    """Bad command-line arguments: one line `error: bfc-drake ...: field '--opt': ...`, exit 2."""

    def error(self, message):
        m = re.match(r"argument ([^:]+): (.*)", message)
        text = f"field '{m.group(1).split('/')[0]}': {m.group(2)}" if m else message
        print(f"error: {self.prog}: {one_line(text)} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="bfc-drake",
        description="Balance-force controller for a humanoid on compliant contacts (Drake).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def scenario_arguments(p):  # SCENARIO and --set
        p.add_argument("scenario", nargs="?", default=None,
                       help=f"scenario YAML file (default: "
                       f"{DEFAULT_SCENARIO.relative_to(SCENARIOS_DIR.parent)} in the repository)")
        p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                       help="override a scenario field, e.g. --set duration=0.5 "
                            "--set contacts[0].stiffness=2e4 (repeatable; values are YAML)")

    def cache_argument(p):  # --no-cache
        p.add_argument("--no-cache", action="store_true",
                       help="build every design afresh and store none (the design cache: "
                            "$BFC_DRAKE_CACHE_DIR, else $XDG_CACHE_HOME/bfc_drake or ~/.cache/bfc_drake)")

    run = sub.add_parser("run", help="simulate a scenario and write its run folder")
    scenario_arguments(run)
    run.add_argument("--out", default=None,
                     help="run folder (default: runs/<scenario name> in the current directory)")
    run.add_argument("--no-record", action="store_true",
                     help="no Meshcat recording (no recording.html)")
    run.add_argument("--camera", choices=CAMERA_VIEWS, default=None,
                     help=f"the recording's camera (default: {DEFAULT_CAMERA})")
    run.add_argument("--live", action="store_true",
                     help="serve Meshcat (its URL is printed), simulate at real time, and stay "
                          "open after the run until Ctrl-C")
    run.add_argument("--port", type=int, default=None,
                     help="Meshcat's port with --live (default: the first free one from 7000; 0: any)")
    cache_argument(run)
    run.set_defaults(func=cmd_run)

    comp = sub.add_parser("compare", help="run the BFC, the constrained BFC and/or the feet-damping "
                          "baseline on one scenario")
    scenario_arguments(comp)
    comp.add_argument("--out", default=None, help="output folder (default: runs/compare_<scenario>)")
    comp.add_argument("--no-record", action="store_true", help="no recordings")
    comp.add_argument("--controllers", default=None,
                      help="comma-separated, from bfc, regulated, constrained, mpc, feet_damping (default: "
                      "bfc,feet_damping; bfc alone for a scenario with a motion, which bfc, regulated "
                      "and mpc follow)")
    cache_argument(comp)
    comp.set_defaults(func=cmd_compare)

    tune = sub.add_parser("tune", help="grid over the baseline's gains (k_p, A_cop, ω_z) on a scenario")
    scenario_arguments(tune)
    tune.add_argument("--out", default=None, help="output folder (default: runs/tune_<scenario>)")
    cache_argument(tune)
    tune.set_defaults(func=cmd_tune)

    bench = sub.add_parser("bench", help="time a scenario's closed loop and attribute its time "
                                         "(no recording)")
    scenario_arguments(bench)
    bench.add_argument("--all", action="store_true",
                       help=f"the paper scenarios {', '.join(PAPER_SCENARIOS)} (instead of SCENARIO)")
    bench.add_argument("--controllers", default=None, metavar="LIST",
                       help="comma-separated, from bfc, regulated, constrained, mpc, feet_damping (as "
                            "compare's): bench the scenario with each, one after the other, and print "
                            "their RTFs and wall-time ratios to the first, e.g. bfc,mpc")
    bench.add_argument("--duration", type=float, default=2.0, help="simulated time (s), default 2")
    bench.add_argument("--no-breakdown", dest="breakdown", action="store_false",
                       help="no attribution: the run alone, its callbacks untimed (one mark per "
                            "step: its wall and CPU time)")
    bench.add_argument("--repeats", type=int, default=None,
                       help="timings of each sampled plant step (the fastest kept), default 1")
    bench.add_argument("--plant-steps", type=int, default=None,
                       help="logged states at which the plant step is timed, default 300")
    bench.add_argument("--compare-layout", action="store_true",
                       help="also time the plant step at the same states for every contact layout")
    bench.add_argument("--json", default=None,
                       help=f"the report file (default: {DEFAULT_BENCH_JSON} in the current directory, "
                            "its folder created; with --batch: the speed-up's, written only if given)")
    bench.add_argument("--batch", type=int, default=None, metavar="N",
                       help="instead: the batch speed-up, N runs of the scenario for --duration, "
                            "serially and then on the cluster (--workers, --scheduler)")
    batch_options(bench)
    cache_argument(bench)
    bench.set_defaults(func=cmd_bench)

    batch = sub.add_parser("batch", help="run scenarios as a batch on Dask (local cluster or --scheduler)")
    batch.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario files (or names)")
    batch.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                       help="override a field of every scenario (repeatable)")
    batch.add_argument("--out", default=None, help="output folder (default: runs/batch)")
    batch.add_argument("--no-record", action="store_true", help="no recordings")
    batch.add_argument("--bench", action="store_true",
                       help="also run the same runs serially first: speed-up and metric check")
    batch_options(batch)
    cache_argument(batch)
    batch.set_defaults(func=cmd_batch)

    rep = sub.add_parser("reproduce", help="every experiment of the paper's §V, and report.md")
    rep.add_argument("--out", default=None, help="output folder (default: runs/reproduce)")
    rep.add_argument("--quick", action="store_true",
                     help="shortened runs (1.5 s: the first push kept), e.g. for CI")
    rep.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override a field of every run (repeatable)")
    rep.add_argument("--no-record", action="store_true", help="no recordings")
    rep.add_argument("--controllers", default=None, metavar="LIST",
                     help="comma-separated, from bfc, regulated, constrained, mpc, feet_damping: the "
                          "judged controllers, the report's columns (default: all five)")
    rep.add_argument("--robot", default=None, choices=preset_names(), metavar="PRESET",
                     help="the robot whose experiments run, from scenarios/<robot>/ (default: humanoid, "
                          f"the top-level files; presets: {', '.join(preset_names())}; output default "
                          "runs/reproduce_<robot>)")
    batch_options(rep)
    cache_argument(rep)
    rep.set_defaults(func=cmd_reproduce)

    atl = sub.add_parser("atlas", help="largest push survived per direction, controller and model error")
    atl.add_argument("scenario", nargs="?", default=None,
                     help="scenario with pushes (default: scenarios/a_two_feet_push.yaml)")
    atl.add_argument("--controllers", default=None, metavar="LIST",
                     help="comma-separated, from the controllers of `bfc-drake compare` (default: all; "
                          "constrained and mpc only where scenarios/<name>_<controller>.yaml exists)")
    atl.add_argument("--directions", type=int, default=None,
                     help="horizontal directions, evenly spaced (default 8)")
    atl.add_argument("--stiffness-errors", type=float, nargs="+", default=None, metavar="E",
                     help="model_error.stiffness levels (default: the scenario's)")
    atl.add_argument("--resolution", type=float, default=None, help="bisection resolution (N), default 10")
    atl.add_argument("--max-push", type=float, default=None,
                     help="top of the bracket (N); default twice the scenario's largest push")
    atl.add_argument("--duration", type=float, default=None, help="run duration (s); default the scenario's")
    atl.add_argument("--criterion", choices=tuple(("stood", "upright")), default=None,
                     help="survived: verdict stood (default) or upright (only a fall fails)")
    atl.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override a field of every run (repeatable)")
    atl.add_argument("--out", default=None, help="output folder (default: runs/atlas_<scenario>; "
                                                 "with --render: the atlas.json's folder)")
    atl.add_argument("--resume", action="store_true", default=None,
                     help="reuse the finished probes an earlier atlas of the same plan left in --out "
                          "(each probe's folder holding this probe's scenario.yaml, to the byte, and a "
                          "completed run) and run only the rest")
    atl.add_argument("--render", default=None, metavar="ATLAS_JSON",
                     help="instead: write atlas.md and the plots again from this atlas.json, with "
                          "the capture-point limit, running no probe")
    batch_options(atl)
    cache_argument(atl)
    atl.set_defaults(func=cmd_atlas)

    rob = sub.add_parser("robots", help="list the robot presets (model, mass, joints, contacts)")
    rob.add_argument("--json", action="store_true", help="print them as JSON")
    rob.set_defaults(func=cmd_robots)
    return parser


def batch_options(p) -> None:
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes, one thread each (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on this Dask scheduler instead of a local cluster")
    p.add_argument("--connect-timeout", type=float, default=None, metavar="S",
                   help="with --scheduler: seconds to reach it and find a worker there before "
                        "giving up (default 10; the connection is retried meanwhile, as a "
                        "scheduler may be starting)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="stop a run after S s of wall time (reported as timed out)")
