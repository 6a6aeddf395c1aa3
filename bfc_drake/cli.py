"""Command line: `bfc-drake run | compare | tune | bench`.

    bfc-drake run [SCENARIO] [--out DIR] [--set key.path=value ...] [--no-record]
                  [--camera three_quarter|side|front] [--live [--port N]]
    bfc-drake compare [SCENARIO] [--out DIR] [--set ...] [--no-record]
    bfc-drake tune [SCENARIO] [--out DIR] [--set ...]
    bfc-drake bench [SCENARIO] [--duration S] [--set key.path=value ...]

Exit codes (design.md "Run outputs"): 0 when the run completed, whether or not the
robot fell; 2 for bad input (one line `error: <file>: field '<field>': ...`, no
traceback); 1 for an internal error, after writing what could be written.
"""

import argparse
import json
import sys
import time
import traceback
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = "scenarios/stand_two_feet.yaml"
CAMERA_VIEWS = ("three_quarter", "side", "front")  # = replay_markers.CAMERA_VIEWS (no pydrake here)

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2


def resolve_scenario_path(arg: str | None) -> Path:
    """A scenario path as given (relative to the current directory) or, failing that,
    relative to the repository root, or a scenario's name in the repository's
    `scenarios/` (`stand_two_feet` or `stand_two_feet.yaml`). The default scenario
    lives in the repository."""
    if arg is None:
        return REPO_ROOT / DEFAULT_SCENARIO
    p = Path(arg)
    if p.is_absolute() or p.exists():
        return p
    for candidate in (REPO_ROOT / p, REPO_ROOT / "scenarios" / p,
                      REPO_ROOT / "scenarios" / f"{arg}.yaml"):
        if candidate.is_file():
            return candidate
    return p


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _load(args):
    from bfc_drake.scenario import load_scenario

    return load_scenario(resolve_scenario_path(args.scenario), args.set)


def _mm(x) -> str:
    return "n/a" if x is None else f"{1000 * x:.1f} mm"


def verdict(metrics: dict, out_dir) -> str:
    """One line: STOOD / FELL / ERROR with the run's headline numbers."""
    name = metrics.get("scenario", "?")
    duration = metrics.get("duration_s")
    if metrics.get("error"):
        head = f"ERROR ({_one_line(metrics['error'])})"
        if duration is not None:
            head += f" at {duration:.2f} s"
    elif metrics.get("fell"):
        t = metrics.get("fall_time_s")
        reason = metrics.get("fall_reason") or "fall"
        head = f"FELL at {t:.2f} s ({reason})" if t is not None else f"FELL ({reason})"
    elif metrics.get("completed"):
        head = f"STOOD {duration:.2f} s"
    else:
        head = f"STOPPED at {duration:.2f} s" if duration is not None else "STOPPED"
    parts = [head]
    if metrics.get("com_error_max_m") is not None:
        parts.append(f"CoM error max {_mm(metrics['com_error_max_m'])}, "
                     f"final {_mm(metrics.get('com_error_final_m'))}")
    contacts = metrics.get("contacts") or {}
    margins = [c["cop_margin_min_m"] for c in contacts.values() if c.get("cop_margin_min_m") is not None]
    ratios = [c["friction_ratio_max"] for c in contacts.values() if c.get("friction_ratio_max") is not None]
    if margins:
        parts.append(f"min CoP margin {1000 * min(margins):.0f} mm")
    if ratios:
        parts.append(f"max friction ratio {max(ratios):.2f}")
    lost = [n for n, c in contacts.items() if c.get("lost_contact")]
    if lost:
        parts.append(f"lost contact {','.join(lost)}")
    wall, rtf = metrics.get("wall_time_s"), metrics.get("realtime_factor")
    if wall is not None:
        parts.append(f"wall {wall:.1f} s" + (f" (RTF {rtf:.2f})" if rtf is not None else ""))
    line = f"{name}: " + ", ".join(parts)
    if out_dir is not None:
        line += f" -> {out_dir}"
    return line


def cmd_run(args) -> int:
    from bfc_drake import simulate

    scenario = _load(args)
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    record = False if args.no_record else None
    result = simulate.run(scenario, out, record=record, camera=args.camera, live=args.live,
                          port=args.port)
    print(verdict(result.metrics, out), flush=True)
    status = EXIT_OK
    if result.metrics.get("error"):
        print(f"error: {_one_line(result.metrics['error'])}", file=sys.stderr)
        status = EXIT_INTERNAL
    if args.live and result.handles is not None and result.handles.meshcat is not None:
        wait_for_interrupt(result.handles.meshcat)
    return status


def wait_for_interrupt(meshcat) -> None:
    """Keep `meshcat` served (the run's files are written) until Ctrl-C."""
    print(f"Meshcat: {meshcat.web_url()} (the run is over and its files are written; "
          "the recording plays in the browser; Ctrl-C to quit)", file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("", file=sys.stderr)


def cmd_compare(args) -> int:
    from bfc_drake.compare import LABELS, compare

    scenario = _load(args)
    if args.no_record:
        scenario.record = False
    out = Path(args.out) if args.out else Path("runs") / f"compare_{scenario.name}"
    try:
        result = compare(scenario, out)
    except ValueError as e:  # not a BFC scenario
        print(f"error: {resolve_scenario_path(args.scenario)}: field 'stabilizer': {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for key, r in result["runs"].items():
        print(f"{LABELS[key]}: " + verdict(r.metrics, out / key), flush=True)
    print(f"comparison: {out / 'comparison.md'}", flush=True)
    failed = [k for k, r in result["runs"].items() if r.metrics.get("error")]
    return EXIT_INTERNAL if failed else EXIT_OK


def cmd_tune(args) -> int:
    from bfc_drake.tuning import tune_baseline

    scenario = _load(args)
    out = Path(args.out) if args.out else Path("runs") / f"tune_{scenario.name}"
    result = tune_baseline(scenario, out, progress=False)
    print((out / "tuning.md").read_text(), flush=True)
    print(f"best: {result['best_row']}", flush=True)
    return EXIT_OK


def _time_system(system, root_context, repeats: int) -> float:
    """Mean time (s) to evaluate all of `system`'s outputs from fixed inputs.

    The system gets its own context, with the state of the diagram's and its
    inputs fixed to their current values; each repeat re-fixes the first input,
    which invalidates the cached outputs, so every evaluation computes afresh.
    """
    sub = system.GetMyContextFromRoot(root_context)
    ctx = system.CreateDefaultContext()
    ctx.SetTimeStateAndParametersFrom(sub)
    values = []
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        values.append(port.Eval(sub))
        port.FixValue(ctx, values[-1])
    outputs = [system.get_output_port(i) for i in range(system.num_output_ports())]
    t0 = time.perf_counter()
    for _ in range(repeats):
        if values:
            system.get_input_port(0).FixValue(ctx, values[0])
        for port in outputs:
            port.Eval(ctx)
    return (time.perf_counter() - t0) / repeats


def _plant_step_time(scenario, q0, tau, steps: int) -> float:
    """Mean wall time (s) of one plant step alone (fixed actuation, no controller)."""
    import numpy as np
    from pydrake.systems.analysis import Simulator

    from bfc_drake.identify import make_contact_plant

    cp = make_contact_plant(scenario)
    sim = Simulator(cp.diagram)
    ctx = cp.plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    cp.plant.SetPositions(ctx, cp.robot, q0)
    cp.plant.get_actuation_input_port(cp.robot).FixValue(ctx, np.asarray(tau))
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(steps * scenario.time_step)
    return (time.perf_counter() - t0) / steps


def cmd_bench(args) -> int:
    import dataclasses as dc

    import numpy as np
    from pydrake.systems.analysis import Simulator

    from bfc_drake import simulate
    from bfc_drake.diagram import set_initial_state

    scenario = dc.replace(_load(args), duration=args.duration, record=False)
    result = simulate.run(scenario, None, record=False, progress=False)
    m = result.metrics
    if m.get("error") or result.handles is None:
        print(f"error: {_one_line(m.get('error'))}", file=sys.stderr)
        return EXIT_INTERNAL
    h = result.handles
    steps_done = max(1, int(round(m["duration_s"] / scenario.time_step)))
    report = {
        "scenario": scenario.name,
        "duration_s": m["duration_s"],
        "fell": m["fell"],
        "build_time_s": m["build_time_s"],
        "wall_time_s": m["wall_time_s"],
        "realtime_factor": m["realtime_factor"],
        "step_ms": 1000 * m["wall_time_s"] / steps_done,
    }
    if args.breakdown:
        tau0 = result.log["tau"][0] if len(result.log.get("tau", [])) else np.zeros(
            h.plant.num_actuated_dofs())
        report["plant_step_ms"] = 1000 * _plant_step_time(scenario, h.q0, tau0, args.plant_steps)
        sim = Simulator(h.diagram)
        root = sim.get_mutable_context()
        set_initial_state(h, root)
        sim.Initialize()
        sim.AdvanceTo(10 * scenario.time_step)  # sampled ports hold real values
        report["system_ms"] = {
            name: 1000 * _time_system(system, root, args.repeats)
            for name, system in (("state_estimator", h.estimator), ("ft_sensors", h.sensors),
                                 ("stabilizer", h.stabilizer), ("whole_body_qp", h.qp),
                                 ("passivity_torque", h.torque))
        }
        ticks_per_step = scenario.time_step / scenario.control_period
        report["controller_tick_ms"] = sum(report["system_ms"].values())
        report["other_step_ms"] = (report["step_ms"] - report["plant_step_ms"]
                                   - ticks_per_step * report["controller_tick_ms"])
    print(f"{scenario.name}: build {report['build_time_s']:.2f} s, simulated "
          f"{report['duration_s']:.2f} s in {report['wall_time_s']:.2f} s "
          f"(RTF {report['realtime_factor']:.2f}, {report['step_ms']:.3f} ms per "
          f"{1000 * scenario.time_step:g} ms step){' FELL' if report['fell'] else ''}")
    if args.breakdown:
        print(f"  plant alone {report['plant_step_ms']:.3f} ms per step; controller tick "
              f"{report['controller_tick_ms']:.3f} ms:")
        for name, ms in report["system_ms"].items():
            print(f"    {name:18s} {ms:.3f} ms")
        print(f"  other (loggers, monitor, framework) {report['other_step_ms']:.3f} ms per step")
    print(json.dumps({"bench": report}))
    return EXIT_OK


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bfc-drake",
        description="Balance-force controller for a humanoid on compliant contacts (Drake).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p):
        p.add_argument("scenario", nargs="?", default=None,
                       help=f"scenario YAML file (default: {DEFAULT_SCENARIO} in the repository)")
        p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                       help="override a scenario field, e.g. --set duration=0.5 "
                            "--set contacts[0].stiffness=2e4 (repeatable; values are YAML)")

    run = sub.add_parser("run", help="simulate a scenario and write its run folder")
    common(run)
    run.add_argument("--out", default=None,
                     help="run folder (default: runs/<scenario name> in the current directory)")
    run.add_argument("--no-record", action="store_true",
                     help="no Meshcat recording (no recording.html)")
    run.add_argument("--camera", choices=CAMERA_VIEWS, default="three_quarter",
                     help="the recording's camera (default: three_quarter)")
    run.add_argument("--live", action="store_true",
                     help="serve Meshcat (its URL is printed), simulate at real time, and stay "
                          "open after the run until Ctrl-C")
    run.add_argument("--port", type=int, default=None,
                     help="Meshcat's port with --live (default: the first free one from 7000; 0: any)")
    run.set_defaults(func=cmd_run)

    comp = sub.add_parser("compare", help="run the BFC and the feet-damping baseline on one scenario")
    common(comp)
    comp.add_argument("--out", default=None, help="output folder (default: runs/compare_<scenario>)")
    comp.add_argument("--no-record", action="store_true", help="no recordings")
    comp.set_defaults(func=cmd_compare)

    tune = sub.add_parser("tune", help="grid over the baseline's gains (k_p, A_cop, ω_z) on a scenario")
    common(tune)
    tune.add_argument("--out", default=None, help="output folder (default: runs/tune_<scenario>)")
    tune.set_defaults(func=cmd_tune)

    bench = sub.add_parser("bench", help="time a scenario's closed loop (no recording)")
    common(bench)
    bench.add_argument("--duration", type=float, default=2.0, help="simulated time (s), default 2")
    bench.add_argument("--no-breakdown", dest="breakdown", action="store_false",
                       help="skip the per-system timing")
    bench.add_argument("--repeats", type=int, default=300, help="evaluations per system timed")
    bench.add_argument("--plant-steps", type=int, default=300, help="plant-alone steps timed")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    from bfc_drake.scenario import ScenarioError

    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - an internal error: report it, exit 1
        traceback.print_exc()
        print(f"error: internal error: {_one_line(f'{type(e).__name__}: {e}')}", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
