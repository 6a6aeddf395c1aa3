"""`bfc-drake bench`: where one closed-loop run's time goes.

One run of the scenario (no recording) with `profiling.CallbackTimer` installed:
per plant step, the wall time and each system's own Python callback time (output
and cache calculations, updates; exclusive of the systems they evaluate), and the
fall monitor's. After the run, the plant's step alone is timed at the loop's own
states: `plant_steps` samples of the logged state, torque and push, spread evenly
over the run, one step each (`profiling.time_plant_steps`); with `compare_layout`,
at the same states for every contact tessellation, interleaved. The framework
(Drake's events, caches, the pybind11 crossings) is the remainder of each sampled
step: its wall time less its callbacks and its plant step. The report checks that
the medians of the parts add up to the median step within 10 %.

With the MPC BFC (`HorizonBalanceForceConfig`), the stabilizer's re-plan (a periodic
update every `solve_period`) is its own row (`mpc_solve`, `mpc_solve_report`):
its time per solve, from the timer's record of each event call, and its outcomes; the
stabilizer's row is then its per-tick outputs alone. Every report has the process's
CPU time per simulated second and its share of the wall time (`cpu_share`: below 1,
other processes took part of the core); without the breakdown the timer marks the
steps alone. `compare_runs` puts several reports of one scenario's controllers side by
side, as ratios to the first (`bfc-drake bench --controllers`).
"""

import dataclasses as dc

import numpy as np

from bfc_drake.config.schema import LAYOUTS, HorizonBalanceForceConfig, Scenario
from bfc_drake.experiments.profiling import MONITOR, CallbackTimer, EventCalls, stats_ms, time_plant_steps
from bfc_drake.loop import simulate
from bfc_drake.systems.horizon_balance_force import STATUS_CODE

# The controller stack: what runs per control tick besides the plant.
CONTROLLER_SYSTEMS = ("state_estimator", "ft_sensors", "stabilizer", "whole_body_qp",
                      "internal_force_regulator", "passivity_torque", "control_hold", "logger",
                      MONITOR)
ADDS_UP = 0.10  # the parts' medians must add up to the median step within this
MPC_SOLVE = "mpc_solve"  # the MPC BFC's re-plan's row, per tick (its per-solve row: "mpc_solve")
LOG_MPC_COLUMNS = 5  # `stabilizer_log_mpc`: status, max |v|, slack, iterations, solves so far


def push_forces(scenario: Scenario, plant, times):
    """The applied spatial forces of the scenario's pushes at each time, for `plant`."""
    from bfc_drake.systems.push import PushGenerator

    push = PushGenerator(plant, scenario.pushes)
    ctx = push.CreateDefaultContext()
    port = push.GetOutputPort("spatial_forces")
    out = []
    for t in times:
        ctx.SetTime(float(t))
        out.append(list(port.Eval(ctx)))
    return out


def bench_scenario(scenario: Scenario, plant_steps: int = 300, repeats: int = 1,
                   compare_layout: bool = False, breakdown: bool = True) -> dict:
    """Run `scenario` once, instrumented, and attribute its time (module docstring)."""
    from bfc_drake.plant.assembly import make_contact_plant

    # Without the breakdown, the steps' wall and CPU time alone (one mark per step).
    timer = CallbackTimer(time_callbacks=breakdown)
    result = simulate.run(scenario, None, record=False, progress=False, profiler=timer)
    m = result.metrics
    report = {
        "scenario": scenario.name,
        "friction_model": scenario.plant.friction_model,
        "contact_layout": scenario.contact_layout,
        "control_period_s": scenario.control_period,
        "duration_s": m["duration_s"],
        "fell": m["fell"],
        "build_time_s": m["build_time_s"],
        "stabilizer_build_time_s": m.get("stabilizer_build_time_s"),
        "wall_time_s": m["wall_time_s"],
        "realtime_factor": m["realtime_factor"],
    }
    if m.get("error") or result.handles is None:
        report["error"] = m.get("error") or "no diagram"
        return report
    steps_done = max(1, int(round(m["duration_s"] / scenario.time_step)))
    report["step_ms"] = 1000 * m["wall_time_s"] / steps_done
    wall, parts = timer.per_step()
    cpu = timer.cpu_time_s()
    if cpu is not None and wall.sum() > 0:
        # The process's CPU time per simulated second, and its share of the wall time:
        # below 1 the machine's other load took some of the core (the loop is one thread).
        report["cpu_per_simulated_s"] = cpu / (len(wall) * scenario.time_step)
        report["cpu_share"] = cpu / float(wall.sum())
    if not breakdown:
        return report
    callbacks = sum(parts.values()) if parts else np.zeros_like(wall)
    controller = sum((v for k, v in parts.items() if k in CONTROLLER_SYSTEMS), np.zeros_like(wall))
    ticks = int(round(scenario.control_period / scenario.time_step))

    def per_tick(v):  # sums over each control tick's plant steps
        if ticks == 1:
            return v
        m = len(v) // ticks
        return v[:m * ticks].reshape(m, ticks).sum(axis=1)

    report["steps_timed"] = int(len(wall))
    report["steps_per_tick"] = ticks
    report["callback_calls_per_step"] = timer.calls / max(1, len(wall))
    report["measured_step_ms"] = stats_ms(wall)
    rows = dict(parts)
    if isinstance(scenario.stabilizer, HorizonBalanceForceConfig):
        # The re-plan apart: the stabilizer's row is then its outputs alone.
        stabilizer = result.handles.stabilizer
        solves = stabilizer_updates(timer, stabilizer)
        solve_per_step = solves.per_step(len(wall))
        name = stabilizer.get_name()
        rows[name] = np.maximum(rows.get(name, np.zeros_like(wall)) - solve_per_step, 0.0)
        rows[MPC_SOLVE] = solve_per_step
        report["mpc_solve"] = mpc_solve_report(solves, scenario.stabilizer, m.get("stabilizer_stats"),
                                               result.log)
    # Per control tick (= per plant step at equal periods).
    report["systems_ms"] = {name: stats_ms(per_tick(v)) for name, v in rows.items()}
    report["controller_stack_ms"] = stats_ms(per_tick(controller))
    report["callbacks_ms"] = stats_ms(per_tick(callbacks))

    # The plant step at the loop's own states: log sample k is the state (and the
    # torque) the plant step starting at t_k used; with the control period equal to
    # the time step, it is step k of `wall`.
    log = result.log
    n_log = len(log["t"])
    if n_log < 2:
        report["error"] = "too short a run to sample its states"
        return report
    pick = np.unique(np.linspace(0, n_log - 2, min(plant_steps, n_log - 1)).round().astype(int))
    x = np.hstack([log["q"], log["v"]])[pick]
    tau = log["tau"][pick]
    layouts = [scenario.contact_layout] + ([lay for lay in LAYOUTS if lay != scenario.contact_layout]
                                           if compare_layout else [])
    plants = {lay: make_contact_plant(dc.replace(scenario, contact_layout=lay)) for lay in layouts}
    forces = push_forces(scenario, plants[layouts[0]].plant, log["t"][pick])
    samples = time_plant_steps(plants, x, tau, forces, repeats=repeats)
    plant_s = samples[scenario.contact_layout]
    report["plant_step_samples"] = int(len(pick))
    report["plant_step_at_loop_states_ms"] = stats_ms(plant_s)
    if compare_layout:
        base = np.median(plant_s)
        report["layouts"] = {
            lay: {**stats_ms(s), "ratio_to_default": float(np.median(s) / base),
                  "patch_triangles": _triangles(lay, scenario)}
            for lay, s in samples.items()
        }
    in_loop = pick[pick < len(wall)] if ticks == 1 else np.zeros(0, int)
    if len(in_loop):
        # Framework = the sampled step's wall time less its callbacks and its plant step.
        sampled = np.searchsorted(pick, in_loop)
        framework = wall[in_loop] - callbacks[in_loop] - plant_s[sampled]
    else:  # several plant steps per tick: the step index and the log index differ
        framework = wall - callbacks - np.median(plant_s)
    report["framework_ms"] = stats_ms(framework)
    # Per plant step, the parts' medians; with several steps per tick the controller's
    # series is bimodal (a tick's step, the held ones), so means.
    stat = "median" if ticks == 1 else "mean"
    report["parts_statistic"] = stat
    medians = {
        "controller stack": stats_ms(controller)[stat],
        "other callbacks": stats_ms(callbacks - controller)[stat],
        "plant step": report["plant_step_at_loop_states_ms"][stat],
        "framework": report["framework_ms"][stat],
    }
    total = sum(medians.values())
    step = report["measured_step_ms"][stat]
    report["parts_median_sum_ms"] = total
    report["parts_add_up"] = bool(abs(total - step) <= ADDS_UP * step)
    report["parts_median_error"] = (total - step) / step
    # The figures the earlier bench reported, under their old names.
    report["plant_step_ms"] = report["plant_step_at_loop_states_ms"]["median"]
    report["controller_tick_ms"] = report["controller_stack_ms"]["median"]
    report["system_ms"] = {k: v["median"] for k, v in report["systems_ms"].items()}
    report["controller_to_plant"] = report["controller_tick_ms"] / report["plant_step_ms"]
    return report


def stabilizer_updates(timer: CallbackTimer, stabilizer) -> EventCalls:
    """The calls of the stabilizer's event callbacks (the MPC BFC's: its re-plan alone),
    as one `profiling.EventCalls` in step order."""
    calls = timer.event_calls(stabilizer)
    if len(calls) == 1:
        return calls[0]
    steps = np.concatenate([c.steps for c in calls] + [np.zeros(0, np.int64)])
    seconds = np.concatenate([c.seconds for c in calls] + [np.zeros(0)])
    order = np.argsort(steps, kind="stable")
    return EventCalls(stabilizer.get_name(), "+".join(c.callback for c in calls) or "none",
                      seconds[order], steps[order])


def solve_log(log: dict) -> tuple[np.ndarray, np.ndarray]:
    """(status code, solver iterations) of each MPC solve in order, from the log's
    `stabilizer_log_mpc` (the last solve's, with the running solve count, held by the
    logger from one solve to the next); empty without that log."""
    mpc = np.asarray(log.get("stabilizer_log_mpc", np.zeros((0, LOG_MPC_COLUMNS))), float)
    if mpc.ndim != 2 or mpc.shape[0] == 0:
        return np.zeros(0), np.zeros(0)
    count = mpc[:, LOG_MPC_COLUMNS - 1]
    _, first = np.unique(count, return_index=True)
    first = first[count[first] > 0]  # before the first solve the log is zeros
    return mpc[first, 0], mpc[first, LOG_MPC_COLUMNS - 2]


def _times_ms(ms: np.ndarray) -> dict:
    """count, median, p99, max and mean of per-call times (ms; None without a call)."""
    if not ms.size:
        return {"count": 0, "median": None, "p99": None, "max": None, "mean": None}
    return {"count": int(ms.size), "median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)),
            "max": float(ms.max()), "mean": float(ms.mean())}


def mpc_solve_report(solves: EventCalls, config: HorizonBalanceForceConfig, stats: dict | None,
                     log: dict) -> dict:
    """The MPC row: time per solve (ms; count timed calls, median, p99, max, mean), the
    same over the solves that ran the QP (`qp_solved`: active, relaxed or fell back; the
    others found v = 0 feasible, or a NaN, without a solve), and the outcomes from the
    system's counters (`stats(context)`) and its log."""
    ms = 1000.0 * solves.seconds
    stats = stats or {}
    counted = int(stats.get("solves", len(ms)))
    outcomes = {k: int(stats.get(key, 0)) for k, key in (
        ("active", "mpc_active"), ("relaxed", "mpc_relaxed"), ("fallbacks", "mpc_fallbacks"),
        ("nan_guards", "nan_guards"))}
    status, iterations = solve_log(log)
    budget_hits = int(np.sum(iterations >= config.max_iterations))
    ran = np.isin(status, [STATUS_CODE[k] for k in ("active", "relaxed", "fallback")])

    def fraction(n):
        return n / counted if counted else None

    return {
        "callback": f"{solves.system}.{solves.callback}",
        "solver": config.solver,
        "warm_start": config.warm_start,
        "solve_period_s": config.solve_period,
        "max_iterations": config.max_iterations,
        **_times_ms(ms),
        # Per call only where the log tells each call's outcome (one log row per solve).
        "qp_solved": _times_ms(ms[ran]) if status.size == ms.size else None,
        "solves": counted,
        "inactive": counted - sum(outcomes.values()),
        **outcomes,
        "fallback_fraction": fraction(outcomes["fallbacks"]),
        "budget_hits": budget_hits,
        "budget_hit_fraction": fraction(budget_hits),
        "iterations_max": int(iterations.max()) if iterations.size else None,
    }


def compare_runs(reports: dict[str, dict]) -> dict:
    """Several controllers' reports of one scenario side by side, as ratios to the first
    (`reports`: label -> `bench_scenario`'s report, in the order run)."""
    first = next(iter(reports.values()))

    def per_sim_s(r):
        return r["wall_time_s"] / r["duration_s"] if r.get("duration_s") else None

    def ratio(a, b):
        return a / b if a is not None and b else None

    def median(r, key):
        return (r.get(key) or {}).get("median")

    runs = {}
    for label, r in reports.items():
        stabilizer = (r.get("systems_ms") or {}).get("stabilizer") or {}
        solve = r.get("mpc_solve") or {}
        runs[label] = {
            "scenario": r["scenario"],
            "realtime_factor": r["realtime_factor"],
            "wall_per_simulated_s": per_sim_s(r),
            "wall_ratio": ratio(per_sim_s(r), per_sim_s(first)),
            "cpu_per_simulated_s": r.get("cpu_per_simulated_s"),
            "cpu_ratio": ratio(r.get("cpu_per_simulated_s"), first.get("cpu_per_simulated_s")),
            "cpu_share": r.get("cpu_share"),
            "median_step_ms": median(r, "measured_step_ms"),
            "median_step_ratio": ratio(median(r, "measured_step_ms"), median(first, "measured_step_ms")),
            "stabilizer_tick_ms": stabilizer.get("mean"),
            "mpc_solve_median_ms": solve.get("median"),
            "mpc_solve_p99_ms": solve.get("p99"),
            "fell": r.get("fell"),
        }
    return {"baseline": next(iter(reports)), "runs": runs}


def comparison_markdown(comparison: dict) -> str:
    """`compare_runs`'s table."""

    def f(value, spec):
        return "–" if value is None else format(value, spec)

    base = comparison["baseline"]
    lines = [f"### Controllers compared (ratios to {base}, from this one invocation)", "",
             f"| controller | scenario | RTF | wall per simulated s (s) | × {base} | median step (ms) | "
             f"× {base} | CPU per simulated s (s) | × {base} | CPU share | stabilizer outputs per tick, "
             "mean (ms) | MPC solve median / p99 (ms) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, r in comparison["runs"].items():
        solve = ("–" if r["mpc_solve_median_ms"] is None
                 else f"{r['mpc_solve_median_ms']:.3f} / {r['mpc_solve_p99_ms']:.3f}")
        lines.append(f"| {label}{' (FELL)' if r['fell'] else ''} | {r['scenario']} | "
                     f"{r['realtime_factor']:.2f} | {f(r['wall_per_simulated_s'], '.3f')} | "
                     f"{f(r['wall_ratio'], '.2f')} | {f(r['median_step_ms'], '.3f')} | "
                     f"{f(r['median_step_ratio'], '.2f')} | {f(r['cpu_per_simulated_s'], '.3f')} | "
                     f"{f(r['cpu_ratio'], '.2f')} | {f(r['cpu_share'], '.2f')} | "
                     f"{f(r['stabilizer_tick_ms'], '.3f')} | {solve} |")
    return "\n".join(lines)


def _triangles(layout: str, scenario: Scenario) -> int:
    """Triangles of one contact's rigid patches (the first contact's) in `layout`."""
    from bfc_drake.robot.contact_model import patch_layout, read_obj_triangles

    spec = scenario.robot.load().contacts[scenario.contacts[0].name]
    return int(sum(len(read_obj_triangles(p.mesh)) for p in patch_layout(spec.kind, layout, spec.size)))


def markdown(report: dict) -> str:
    """One scenario's table (per plant step, ms)."""
    r = report
    lines = [f"### {r['scenario']} ({r['friction_model']}, {r['contact_layout']}, control "
             f"{1000 * r['control_period_s']:g} ms): RTF {r['realtime_factor']:.2f}, "
             f"{r['step_ms']:.3f} ms per step",
             "", "| part | median (ms) | p99 (ms) | mean (ms) |", "|---|---|---|---|"]

    def row(name, s, bold=False):
        b = "**" if bold else ""
        lines.append(f"| {b}{name}{b} | {s['median']:.3f} | {s['p99']:.3f} | {s['mean']:.3f} |")

    if "systems_ms" not in r:
        return "\n".join(lines[:1])
    for name, s in sorted(r["systems_ms"].items(), key=lambda kv: -kv[1]["mean"]):
        row(name, s)
    ticks = r.get("steps_per_tick", 1)
    tick = "per tick" if ticks == 1 else f"per tick of {ticks} steps; the systems above too"
    row(f"controller stack ({tick})", r["controller_stack_ms"], bold=True)
    row("all callbacks", r["callbacks_ms"])
    row(f"plant step at {r['plant_step_samples']} loop states", r["plant_step_at_loop_states_ms"], bold=True)
    row("framework (remainder)", r["framework_ms"])
    row("measured step", r["measured_step_ms"], bold=True)
    lines.append("")
    stat = r.get("parts_statistic", "median")
    lines.append(f"{stat.capitalize()}s of the parts per step add up to {r['parts_median_sum_ms']:.3f} ms "
                 f"against the {stat} step's {r['measured_step_ms'][stat]:.3f} ms "
                 f"({100 * r['parts_median_error']:+.1f} %"
                 f"{'' if r['parts_add_up'] else ', OUTSIDE 10 %'}); controller stack / plant step "
                 f"{r['controller_to_plant']:.2f}; {r['callback_calls_per_step']:.0f} timed callbacks "
                 "per step" + ("" if r.get("cpu_share") is None else
                               f"; the process had {100 * r['cpu_share']:.0f} % of a core") + ".")
    if "mpc_solve" in r:
        lines += ["", mpc_markdown(r["mpc_solve"])]
    if "layouts" in r:
        lines += ["", "| contact layout | triangles per contact | plant step median (ms) | p99 (ms) | "
                  "ratio |", "|---|---|---|---|---|"]
        for lay, s in r["layouts"].items():
            lines.append(f"| {lay} | {s['patch_triangles']} | {s['median']:.3f} | {s['p99']:.3f} | "
                         f"{s['ratio_to_default']:.2f} |")
    return "\n".join(lines)


def mpc_markdown(solve: dict) -> str:
    """The MPC row (`mpc_solve_report`): per solve, not per tick."""

    def ms(row, key):
        return "–" if row[key] is None else f"{row[key]:.3f}"

    def share(n, key):
        return f"{n} ({'–' if solve[key] is None else f'{100 * solve[key]:.1f} %'})"

    warm = "warm-started" if solve["warm_start"] else "cold"
    lines = [
        "| MPC solve, per solve | median (ms) | p99 (ms) | max (ms) | solves | solver | fell back | "
        f"hit the budget ({solve['max_iterations']} iterations) |",
        "|---|---|---|---|---|---|---|---|",
        f"| {solve['callback']}, every {1000 * solve['solve_period_s']:g} ms | {ms(solve, 'median')} | "
        f"{ms(solve, 'p99')} | {ms(solve, 'max')} | {solve['count']} | {solve['solver']}, {warm} | "
        f"{share(solve['fallbacks'], 'fallback_fraction')} | "
        f"{share(solve['budget_hits'], 'budget_hit_fraction')} |",
    ]
    qp = solve.get("qp_solved")
    if qp is not None:
        lines.append(f"| those that ran the QP (active, relaxed, fell back) | {ms(qp, 'median')} | "
                     f"{ms(qp, 'p99')} | {ms(qp, 'max')} | {qp['count']} | | | |")
    return "\n".join([
        *lines,
        "",
        f"Of the {solve['solves']} solves: {solve['inactive']} inactive (v = 0 feasible, no solve), "
        f"{solve['active']} active, {solve['relaxed']} relaxed, {solve['nan_guards']} NaN guards; "
        f"most iterations {solve['iterations_max'] if solve['iterations_max'] is not None else '–'}. "
        f"The `{MPC_SOLVE}` row above is the same time per control tick.",
    ])
