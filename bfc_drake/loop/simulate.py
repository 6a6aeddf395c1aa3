"""`run(scenario)`: simulate a scenario's diagram, monitor it, and write its files.

The run folder gets `scenario.yaml` (resolved), `log.npz` (up to and including the
final time), `plots/`, when recording `recording.html` (self-contained,
`Meshcat.StaticHtml()`), and last `metrics.json`, atomically, with the real outcome
(a failure to write the others included). What an earlier run wrote there is removed
first. A fall (CoM too low or too far, a non-contact body touching the environment),
a NaN, an exception, a signal (`bfc_drake.loop.interrupt`) or the wall-time limit of
`run(..., wall_time_limit=...)` (the run is then `timed_out`) ends the run early; every
file is still written. A controller design that fails for the scenario's values is
bad input (`config.errors.DesignError`), raised before anything is written.
"""

import dataclasses as dc
import shutil
import sys
import time
import traceback
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from bfc_drake import design_cache, run_costs
from bfc_drake.config.design_errors import design_error_fields
from bfc_drake.config.errors import DesignError, one_line
from bfc_drake.config.loading import dump_scenario
from bfc_drake.config.schema import Scenario
from bfc_drake.loop import interrupt
from bfc_drake.loop import metrics as metrics_mod
from bfc_drake.loop.diagram import DiagramHandles, build_diagram, set_initial_state
from bfc_drake.math.compiled_kernels import all_finite
from bfc_drake.systems.event_log import run_events
from bfc_drake.systems.replay_markers import RECORDING_FPS


class MeshcatPortError(RuntimeError):
    """`run(live=True)`: Meshcat cannot serve on `port` (None: on any port from 7000)."""

    def __init__(self, port: int | None, message: str):
        super().__init__(message)
        self.port = port


@dc.dataclass
class Run:
    """The outcome of one run."""

    scenario: Scenario
    out_dir: Path | None
    metrics: dict
    log: dict
    handles: DiagramHandles | None = None

    @property
    def fell(self) -> bool:
        return bool(self.metrics.get("fell"))


class FallMonitor:
    """Simulator monitor: stops the run on a fall or a non-finite state."""

    CHECK_PERIOD = 0.005  # s: the fall checks cost 0.4 ms; a fall takes far longer than this

    def __init__(self, handles: DiagramHandles, scenario: Scenario, deadline: float | None = None):
        self.h = handles
        self.deadline = deadline  # time.perf_counter() after which the run stops (timed out)
        self.timed_out = False
        self._next_check = 0.0
        self.cfg = scenario.monitor
        self.reason = None
        self.time = None
        plant, sg = handles.plant, handles.scene_graph
        inspector = sg.model_inspector()
        self._allowed = set()
        for g in handles.contacts.values():
            self._allowed.update(g.patch_ids)
        self._robot_bodies = {int(i) for i in plant.GetBodyIndices(handles.robot)}
        self._inspector = inspector
        # A geometry's robot body (its name) or None, looked up once per geometry: the
        # environment's side of every pad's surface would otherwise cost two lookups a check.
        self._robot_body_of = {}

    def __call__(self, root_context):
        if interrupt.requested() is not None:
            return EventStatus.ReachedTermination(None, "interrupted")
        if self.deadline is not None and time.perf_counter() > self.deadline:
            self.timed_out = True
            return EventStatus.ReachedTermination(None, "wall time limit")
        h = self.h
        plant_ctx = h.plant.GetMyContextFromRoot(root_context)
        x = h.plant.GetPositionsAndVelocities(plant_ctx, h.robot)
        t = root_context.get_time()
        if not all_finite(x):
            return self._stop(t, "non-finite plant state")
        if t < self._next_check:
            return EventStatus.Succeeded()
        self._next_check = t + self.CHECK_PERIOD - 1e-9
        est = h.estimator.GetOutputPort("com_state").Eval(
            h.estimator.GetMyContextFromRoot(root_context))
        com = est[:3]
        if com[2] < self.cfg.com_height_min:
            return self._stop(t, f"CoM height {com[2]:.3f} m below {self.cfg.com_height_min} m")
        err = np.linalg.norm(com - h.com_reference(t, root_context))
        if err > self.cfg.com_error_max:
            return self._stop(t, f"CoM error {err:.3f} m above {self.cfg.com_error_max} m")
        touching = self._touching_body(plant_ctx)
        if touching:
            return self._stop(t, f"body '{touching}' touched the environment")
        return EventStatus.Succeeded()

    def _touching_body(self, plant_ctx):
        results = self.h.plant.get_contact_results_output_port().Eval(plant_ctx)
        plant = self.h.plant
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            for b in (info.bodyA_index(), info.bodyB_index()):
                if int(b) in self._robot_bodies:
                    return plant.get_body(b).name()
        robot_body_of = self._robot_body_of
        for i in range(results.num_hydroelastic_contacts()):
            s = results.hydroelastic_contact_info(i).contact_surface()
            for gid in (s.id_M(), s.id_N()):
                if gid in self._allowed:
                    continue
                if gid not in robot_body_of:
                    body = plant.GetBodyFromFrameId(self._inspector.GetFrameId(gid))
                    robot_body_of[gid] = (body.name() if body is not None
                                          and int(body.index()) in self._robot_bodies else None)
                if robot_body_of[gid] is not None:
                    return robot_body_of[gid]
        return None

    def _stop(self, t, reason):
        self.reason, self.time = reason, t
        return EventStatus.ReachedTermination(None, reason)


# What a run writes into its folder; a rerun removes these first (docs/run_outputs.md).
OWNED_FILES = ("scenario.yaml", "metrics.json", "log.npz", "recording.html")
OWNED_DIRS = ("plots",)


def prepare_run_folder(out: Path) -> None:
    """Create `out` and remove what an earlier run wrote there (its files and `plots/`).

    Only those names, and only as the kind the run writes them (a file, a folder):
    anything else is left alone, and a write that it blocks then fails the run.
    """
    out.mkdir(parents=True, exist_ok=True)
    for name in OWNED_FILES:
        p = out / name
        if p.is_symlink() or p.is_file():
            p.unlink()
    for name in OWNED_DIRS:
        p = out / name
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)


def run(
    scenario: Scenario,
    out_dir: Path | str | None = None,
    record: bool | None = None,
    progress: bool = True,
    controller_label: str | None = None,
    camera: str = "three_quarter",
    live: bool = False,
    port: int | None = None,
    profiler=None,
    wall_time_limit: float | None = None,
) -> Run:
    """Simulate `scenario`; write its files into `out_dir` (if given).

    `profiler`: a `profiling.CallbackTimer` that times every system's callbacks and
    the monitor during the simulation (`bfc-drake bench`).

    `wall_time_limit` (s, from the call, the build included) stops the simulation at
    the first step past it: the run is written with `completed: false`, `timed_out:
    true` and the verdict `timed_out`.

    Raises `config.errors.DesignError` (before writing anything) when the controller's
    design fails for the scenario's values. A signal (`bfc_drake.loop.interrupt`) stops
    the simulation at the next step; the folder is then written as interrupted.

    `camera` is the recording's view (`replay_markers.CAMERA_VIEWS`). `live` serves
    Meshcat on `port` (default: Drake's, the first free port from 7000; 0: any
    free port), prints its URL on stderr and simulates at real time where the
    machine allows; the Meshcat stays up as long as the returned run's handles.

    A scenario a file would be refused for raises `ScenarioError` first, before
    anything is built or written (`config.api_checks.validate_scenario`).
    """
    from bfc_drake.config.api_checks import validate_scenario  # noqa: PLC0415 - run's own check

    validate_scenario(scenario)
    with interrupt.protected():
        return _run(scenario, out_dir, record, progress, controller_label, camera, live, port,
                    profiler, wall_time_limit)


def _run(scenario, out_dir, record, progress, controller_label, camera="three_quarter", live=False,
         port=None, profiler=None, wall_time_limit=None) -> Run:
    deadline = None if wall_time_limit is None else time.perf_counter() + wall_time_limit
    record = scenario.record if record is None else record
    out = Path(out_dir) if out_dir is not None else None
    events: list[dict] = []
    meshcat = None
    if live:
        # Drake's default port (the first free one from 7000) unless one is given.
        try:
            meshcat = Meshcat(MeshcatParams(host="localhost", port=port, show_stats_plot=True))
        except RuntimeError as e:  # the port is taken: nothing is written
            raise MeshcatPortError(port, one_line(e)) from None
        print(f"Meshcat (live): {meshcat.web_url()}", file=sys.stderr, flush=True)
    elif record:
        meshcat = Meshcat(MeshcatParams(host="localhost", port=0, show_stats_plot=False))
    handles = None
    sim = None
    monitor = None
    error = None
    wall0 = time.perf_counter()
    build_start = wall0
    cache_before = (design_cache.stats(), len(design_cache.entries_used()))
    build_s = start_s = None
    if progress:  # a motion's reference can take a minute to build: say what is going on
        what = "posture, designs and reference" if scenario.motion is not None else "posture and designs"
        print(f"  building the diagram ({what}); Ctrl-C stops it", file=sys.stderr, flush=True)
    try:
        # A signal stops the build at once (`interrupt.interruptible`): the folder then
        # says interrupted at t = 0, with no diagram to log.
        with interrupt.interruptible():
            if profiler is not None:
                with profiler.install():
                    handles = build_diagram(scenario, meshcat, camera=camera)
            else:
                handles = build_diagram(scenario, meshcat, camera=camera)
        build_s = time.perf_counter() - wall0
    except interrupt.Interrupted:
        handles = None
    except Exception as e:  # noqa: BLE001 - a design failure is bad input; others are reported
        if interrupt.requested() is not None:  # the signal's exception, changed on its way
            handles = None
        else:
            fields = design_error_fields(e, scenario.stabilizer, scenario.motion)
            if fields is not None:
                raise DesignError(fields, one_line(e)) from None
            error = f"{type(e).__name__}: {e}"
            events.append({"time": 0.0, "system": "build_diagram", "kind": "exception",
                           "detail": error, "traceback": traceback.format_exc(limit=5)})
    failures = []  # writes that failed: in metrics.json's error, and exit 1
    if out is not None:
        prepare_run_folder(out)
        try:
            (out / "scenario.yaml").write_text(dump_scenario(scenario))
        except OSError as e:
            failures.append(f"writing scenario.yaml: {type(e).__name__}: {e}")
    if handles is None:
        metrics = _unbuilt_metrics(scenario, controller_label, error, failures, events,
                                   time.perf_counter() - wall0)
        if out is not None:
            _write_metrics_last(out, metrics)
        return Run(scenario, out, metrics, {}, None)
    try:
        sim = Simulator(handles.diagram)
        ctx = sim.get_mutable_context()
        set_initial_state(handles, ctx)
        monitor = FallMonitor(handles, scenario, deadline)
        sim.set_monitor(monitor if profiler is None else profiler.monitor(monitor))
        if record:
            # Live, the browser also follows the run as it goes.
            meshcat.StartRecording(frames_per_second=RECORDING_FPS, set_visualizations_while_recording=live)
        if live:
            sim.set_target_realtime_rate(1.0)
        sim.Initialize()
        if profiler is not None:
            profiler.reset()  # the steps, not the initialization
        wall0 = time.perf_counter()
        start_s = wall0 - build_start  # from the build's start to the first step
        step = max(scenario.duration / 10, 0.1)
        t = 0.0
        while (t < scenario.duration - 1e-9 and monitor.reason is None and not monitor.timed_out
               and interrupt.requested() is None):
            t = min(t + step, scenario.duration)
            sim.AdvanceTo(t)
            if progress:
                com = handles.estimator.GetOutputPort("com_state").Eval(
                    handles.estimator.GetMyContextFromRoot(ctx))[:3]
                err = np.linalg.norm(com - handles.com_reference(ctx.get_time(), ctx))
                print(
                    f"  t = {ctx.get_time():5.2f} s  CoM error {1000 * err:6.1f} mm  "
                    f"wall {time.perf_counter() - wall0:6.1f} s",
                    file=sys.stderr, flush=True,
                )
        # The sample at the final time (the simulator stops before its events). After a
        # non-finite state the controllers may fail on it: then the log ends a step early.
        try:
            handles.logger.sample_final(handles.logger.GetMyContextFromRoot(sim.get_context()))
        except Exception as e:  # noqa: BLE001 - the run's outcome is the monitor's, not this
            events.append({"time": sim.get_context().get_time(), "system": "logger",
                           "kind": "final_sample_failed", "detail": f"{type(e).__name__}: {e}"})
    except Exception as e:  # noqa: BLE001 - a run fault is reported, never lost
        error = f"{type(e).__name__}: {e}"
        events.append({"time": sim.get_context().get_time() if sim else 0.0, "system": "simulator",
                       "kind": "exception", "detail": error,
                       "traceback": traceback.format_exc(limit=5)})
    wall = time.perf_counter() - wall0
    loop_end = time.perf_counter()
    ctx = sim.get_context()
    log = metrics_mod.collect_log(handles, ctx)
    # The contact transitions' events first: metrics.json keeps the first 200 (a regulator
    # can log hundreds of infeasible distributions in a run).
    events.extend(run_events((handles.reference, handles.controller and handles.controller.touch_down,
                              handles.qp, handles.torque, handles.stabilizer, handles.regulator), ctx))
    signum = interrupt.requested()
    timed_out = monitor is not None and monitor.timed_out
    metrics = metrics_mod.compute_metrics(
        scenario, handles, log,
        fell=monitor is not None and monitor.reason is not None,
        fall_time=monitor.time if monitor else None,
        fall_reason=monitor.reason if monitor else None,
        completed=error is None and signum is None and not timed_out,
        wall_time=wall, build_time=build_s, events=events,
        controller=controller_label or type(scenario.stabilizer).__name__,
        sim_time=ctx.get_time(), context=ctx,
    )
    metrics["interrupted"] = signum is not None
    metrics["timed_out"] = timed_out
    if timed_out:
        metrics["wall_time_limit_s"] = wall_time_limit
    if signum is not None:
        metrics["signal"] = interrupt.name(signum)
    if error is not None:
        metrics["error"] = error
    if out is not None:
        _write_run_folder(out, scenario, handles, metrics, log, meshcat if record else None, failures)
    metrics["verdict"] = metrics_mod.verdict_key(metrics)
    if error is None and profiler is None and ctx.get_time() > 0.0:
        _record_costs(scenario, metrics, cache_before, start_s, wall, ctx.get_time(),
                      time.perf_counter() - loop_end, out is not None and record)
    return Run(scenario, out, metrics, log, handles)


def _record_costs(scenario, metrics, cache_before, start_s, sim_wall_s, simulated_s, write_s,
                  recorded) -> None:
    """This run's line in the machine's cost history (`bfc_drake.run_costs`), which the
    batch commands' estimates read: its build (and whether the design cache served it),
    its simulation speed, its folder's writing."""
    if start_s is None:
        return
    stats_before, used_before = cache_before
    stats = design_cache.stats()
    hits = stats["hits"] - stats_before["hits"]
    misses = stats["misses"] - stats_before["misses"]
    if design_cache.cache_dir() is None:
        cache = "off"
    else:
        cache = "miss" if misses else ("hit" if hits else "none")
    controller = metrics.get("controller") or type(scenario.stabilizer).__name__
    run_costs.record({
        "design": run_costs.design_digest(scenario),
        "rate": f"{scenario.name}|{controller}",
        "kind": run_costs.scenario_kind(scenario),
        "cache": cache, "entries": design_cache.entries_used()[used_before:],
        "build_s": start_s, "simulated_s": simulated_s, "sim_wall_s": sim_wall_s,
        "write_s": write_s, "recorded": bool(recorded),
    })


def _unbuilt_metrics(scenario, controller_label, error, failures, events, wall) -> dict:
    """metrics.json of a run whose diagram was not built: an internal error, or a signal
    during the build (`interrupted` at t = 0, `build_interrupted`; `wall_time_s` the
    time until the signal)."""
    if error is not None:
        return {"scenario": scenario.name, "completed": False, "interrupted": False,
                "verdict": "error", "error": "; ".join([error, *failures]), "events": events}
    signum = interrupt.requested()
    metrics = {"scenario": scenario.name,
               "controller": controller_label or type(scenario.stabilizer).__name__,
               "duration_s": 0.0, "completed": False, "interrupted": True,
               "signal": interrupt.name(signum), "build_interrupted": True, "timed_out": False,
               "fell": False, "fall_time_s": None, "fall_reason": None,
               "wall_time_s": wall, "build_time_s": None,
               "events": events, "num_events": len(events)}
    if failures:
        metrics["error"] = "; ".join(failures)
    return metrics


def _write_run_folder(out, scenario, handles, metrics, log, meshcat, failures) -> None:
    """log.npz, plots/, recording.html, then metrics.json last (atomically), with any
    failure to write the others in it (`failures`, and these): `completed: false` and
    an `error`."""

    def attempt(what, write):
        try:
            write()
        except Exception as e:  # noqa: BLE001 - reported in metrics.json and the exit code
            failures.append(f"writing {what}: {type(e).__name__}: {e}")

    from bfc_drake.loop import plots  # matplotlib: 0.5 s of imports, not before the first step

    attempt("log.npz", lambda: metrics_mod.write_log(out, log))
    if len(log.get("t", [])) >= 1:
        halves = {n: c.half_size for n, c in handles.contacts.items()}
        attempt("plots", lambda: plots.run_plots(log, out, scenario.pushes, halves))
    if meshcat is not None:
        def recording():
            meshcat.StopRecording()
            meshcat.PublishRecording()
            (out / "recording.html").write_text(meshcat.StaticHtml())
        attempt("recording.html", recording)
    if failures:
        metrics["completed"] = False
        metrics["error"] = "; ".join(([metrics["error"]] if metrics.get("error") else []) + failures)
    _write_metrics_last(out, metrics)


def _write_metrics_last(out, metrics) -> None:
    metrics["verdict"] = metrics_mod.verdict_key(metrics)
    try:
        metrics_mod.write_metrics(out, metrics)
    except Exception as e:  # noqa: BLE001 - nothing on disk can say it: the caller reports it
        metrics["completed"] = False
        msg = f"writing metrics.json: {type(e).__name__}: {e}"
        metrics["error"] = f"{metrics['error']}; {msg}" if metrics.get("error") else msg
