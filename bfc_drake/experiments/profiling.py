"""Where a closed-loop run's time goes (`bfc-drake bench`).

`CallbackTimer` measures, during the actual run, the time each LeafSystem spends in
its own Python callbacks: output-port calculations, cache-entry calculations and
events (updates, initialization, publishes). While `CallbackTimer.install()` is
active, every callback a `LeafSystem` declares is wrapped with a `perf_counter`
timer; the time of a callback that evaluates another system's output (the QP's
output calc evaluating the estimator's ports) is *exclusive*: each system is
charged only for its own code. The simulator's monitor (the fall monitor) is timed
as its own part and delimits the plant steps: per step, the wall time from the end
of one monitor call to the end of the next, and each system's callback time in it.
Event callbacks (updates, publishes) are also recorded call by call (`event_calls`):
a periodic update that runs every few steps (the MPC BFC's re-plan) has its own time
per call, beside its system's time per step. The process's CPU time over the steps
(`cpu_time_s`) says how much of a core the run had on a shared machine.

What is not in a Python callback is the plant's step (C++: geometry, contact solver)
and Drake's framework (events, caches, the pybind11 crossings). `time_plant_steps`
times the plant step alone at the loop's own logged states and torques, one step
each (`bench` then reports the framework as the remainder).
"""

import contextlib
import dataclasses as dc
import functools
import time

import numpy as np
from pydrake.systems.framework import LeafSystem, ValueProducer

# LeafSystem methods whose callable argument is a callback: (name, index of the callable
# among the positional arguments after self, its keyword).
_DECLARATIONS = (
    ("DeclareVectorOutputPort", 2, "calc"),
    ("DeclareAbstractOutputPort", 2, "calc"),
    ("DeclarePeriodicUnrestrictedUpdateEvent", 2, "update"),
    ("DeclarePeriodicDiscreteUpdateEvent", 2, "update"),
    ("DeclarePeriodicPublishEvent", 2, "publish"),
    ("DeclareInitializationDiscreteUpdateEvent", 0, "update"),
    ("DeclareInitializationUnrestrictedUpdateEvent", 0, "update"),
    ("DeclareInitializationPublishEvent", 0, "publish"),
    ("DeclareForcedPublishEvent", 0, "publish"),
)
# The declarations among them whose callback is an event's (recorded call by call).
_EVENT_DECLARATIONS = frozenset(name for name, _, _ in _DECLARATIONS if name.endswith("Event"))
MONITOR = "fall_monitor"


@dc.dataclass(frozen=True)
class EventCalls:
    """One event callback's calls in the timed steps (`CallbackTimer.event_calls`).

    Attributes:
        system: the name of the system that declared it.
        callback: the callback's own name (e.g. `_replan`).
        seconds: each call's exclusive time (s), in call order.
        steps: the plant step each call fell in (an index into `CallbackTimer.steps`).
    """

    system: str
    callback: str
    seconds: np.ndarray
    steps: np.ndarray

    def per_step(self, num_steps: int) -> np.ndarray:
        """The callback's time in each of the first `num_steps` steps (s; 0 without a call)."""
        inside = self.steps < num_steps
        return np.bincount(self.steps[inside], weights=self.seconds[inside], minlength=num_steps)


class CallbackTimer:
    """Exclusive callback time per system and per plant step (module docstring)."""

    def __init__(self, time_callbacks: bool = True):
        """Without `time_callbacks`, `install` wraps nothing: only the monitor's steps
        (their wall and CPU time) are timed, one mark per step (`bench --no-breakdown`)."""
        self.time_callbacks = time_callbacks
        self._owners = {}  # id(system) -> system
        self._pending = []  # wrapped ValueProducer calcs not yet owned by a cache entry
        self._stack = []  # [start, time in nested callbacks]
        self._bucket = {}  # id(system) or MONITOR -> s, in the current step
        self._last_mark = None
        self.steps = []  # per step: (wall s, {key: s})
        self.calls = 0
        self._events = {}  # (id(system), callback name) -> [(step index, exclusive s)]
        self._cpu_marks = [None, None]  # process CPU time at reset() and at the last step's end

    # -- wrapping ------------------------------------------------------------------
    def _wrap(self, owner_ref, fn, event: bool = False):
        """`fn` timed, charged to the system in `owner_ref[0]`; an `event` callback's
        calls are also recorded one by one."""
        timer = self
        callback = getattr(fn, "__name__", "?")

        @functools.wraps(fn)
        def timed(*args, **kwargs):
            stack = timer._stack
            frame = [time.perf_counter(), 0.0]
            stack.append(frame)
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - frame[0]
                stack.pop()
                if stack:
                    stack[-1][1] += elapsed
                key = owner_ref[0]
                own = elapsed - frame[1]
                timer._bucket[key] = timer._bucket.get(key, 0.0) + own
                timer.calls += 1
                if event:
                    timer._events.setdefault((key, callback), []).append((len(timer.steps), own))

        return timed

    @contextlib.contextmanager
    def install(self):
        """Wrap the callbacks of every LeafSystem constructed inside the `with` (with
        `time_callbacks`; else nothing)."""
        if not self.time_callbacks:
            yield self
            return
        saved = {name: getattr(LeafSystem, name) for name, _, _ in _DECLARATIONS
                 if hasattr(LeafSystem, name)}
        saved_cache = LeafSystem.DeclareCacheEntry
        saved_vp = ValueProducer.__init__
        timer = self

        def patch(name, index, keyword):
            original = saved[name]

            event = name in _EVENT_DECLARATIONS

            def declare(system, *args, **kwargs):
                timer._owners[id(system)] = system
                ref = [id(system)]
                if keyword in kwargs:
                    kwargs[keyword] = timer._wrap(ref, kwargs[keyword], event)
                elif len(args) > index and callable(args[index]):
                    args = (*args[:index], timer._wrap(ref, args[index], event), *args[index + 1:])
                return original(system, *args, **kwargs)

            return declare

        def value_producer(producer, *args, **kwargs):
            ref = [None]  # owned by the cache entry that takes this producer
            timer._pending.append(ref)
            if "calc" in kwargs:
                kwargs["calc"] = timer._wrap(ref, kwargs["calc"])
            elif len(args) >= 2:
                args = (args[0], timer._wrap(ref, args[1]), *args[2:])
            return saved_vp(producer, *args, **kwargs)

        def declare_cache(system, *args, **kwargs):
            timer._owners[id(system)] = system
            for ref in timer._pending:
                ref[0] = id(system)
            timer._pending.clear()
            return saved_cache(system, *args, **kwargs)

        for name, index, keyword in _DECLARATIONS:
            if name in saved:
                setattr(LeafSystem, name, patch(name, index, keyword))
        LeafSystem.DeclareCacheEntry = declare_cache
        ValueProducer.__init__ = value_producer
        try:
            yield self
        finally:
            for name, original in saved.items():
                setattr(LeafSystem, name, original)
            LeafSystem.DeclareCacheEntry = saved_cache
            ValueProducer.__init__ = saved_vp

    def monitor(self, monitor):
        """The simulator monitor, timed; each call closes one plant step."""
        timer = self

        def timed(root_context):
            t0 = time.perf_counter()
            try:
                return monitor(root_context)
            finally:
                t1 = time.perf_counter()
                bucket = timer._bucket
                bucket[MONITOR] = bucket.get(MONITOR, 0.0) + (t1 - t0)
                if timer._last_mark is not None:  # the first call is the initialization's
                    timer.steps.append((t1 - timer._last_mark, bucket))
                    timer._cpu_marks[1] = time.process_time()
                timer._bucket = {}
                timer._last_mark = t1

        return timed

    def reset(self):
        """Forget the steps so far (e.g. the initialization); the next step starts now."""
        self.steps.clear()
        self._bucket = {}
        self.calls = 0
        self._events.clear()
        self._cpu_marks = [time.process_time(), None]
        self._last_mark = time.perf_counter()

    def cpu_time_s(self) -> float | None:
        """This process's CPU time over the timed steps (s; None before a step): beside
        their wall time, the share of a core the run had (other processes' load
        lowers it; the loop is one thread)."""
        start, end = self._cpu_marks
        return None if start is None or end is None else end - start

    # -- results -------------------------------------------------------------------
    def name(self, key) -> str:
        if key == MONITOR:
            return MONITOR
        system = self._owners.get(key)
        return system.get_name() if system is not None else "?"

    def per_step(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(wall time per step, {system name: callback time per step}), in seconds."""
        wall = np.array([w for w, _ in self.steps])
        keys = sorted({k for _, b in self.steps for k in b}, key=lambda k: self.name(k))
        parts = {}
        for key in keys:
            name = self.name(key)
            values = np.array([b.get(key, 0.0) for _, b in self.steps])
            parts[name] = parts[name] + values if name in parts else values
        return wall, parts

    def event_calls(self, system=None) -> list[EventCalls]:
        """Every event callback's calls in the timed steps (those of a step the monitor
        has not closed yet left out), or only those `system` declared; in the order of
        their first call."""
        out = []
        for (key, callback), calls in self._events.items():
            if system is not None and key != id(system):
                continue
            steps = np.array([k for k, _ in calls], dtype=np.int64)
            seconds = np.array([s for _, s in calls], dtype=float)
            done = steps < len(self.steps)
            out.append(EventCalls(self.name(key), callback, seconds[done], steps[done]))
        return out


def stats_ms(values_s: np.ndarray) -> dict:
    """median, p99 and mean of a per-step series, in ms."""
    v = 1000.0 * np.asarray(values_s, float)
    if v.size == 0:
        return {"median": None, "p99": None, "mean": None}
    return {"median": float(np.median(v)), "p99": float(np.percentile(v, 99)),
            "mean": float(np.mean(v))}


def time_plant_steps(plants: dict, states: np.ndarray, torques: np.ndarray, forces: list,
                     repeats: int = 1) -> dict:
    """Seconds of one plant step per sample and plant, interleaved.

    `plants`: label -> `identify.ContactPlant` (built from the scenario, perhaps with
    another contact layout). Sample k sets the robot's state to `states[k]`, the
    actuation to `torques[k]` and the applied forces to `forces[k]`, then evaluates
    the plant's discrete step (`EvalUniquePeriodicDiscreteUpdate`: geometry query,
    contact solver) once. Drake's SAP and lagged solvers start from the state's own
    velocities, so the step from a logged state is the loop's step, warm start
    included. Samples are interleaved across the plants, so a change in the
    machine's load affects each alike.
    """
    from pydrake.systems.analysis import InitializeParams, Simulator

    setups = {}
    for label, cp in plants.items():
        sim = Simulator(cp.diagram)
        ctx = sim.get_mutable_context()
        setups[label] = (cp, sim, ctx, cp.plant.GetMyMutableContextFromRoot(ctx))
    params = InitializeParams(suppress_initialization_events=True)
    out = {label: [] for label in plants}
    for k in range(len(states)):
        for label, (cp, sim, ctx, plant_ctx) in setups.items():
            plant = cp.plant
            h = plant.time_step()
            plant.get_actuation_input_port(cp.robot).FixValue(plant_ctx, torques[k])
            plant.get_applied_spatial_force_input_port().FixValue(plant_ctx, forces[k])
            best = np.inf
            for _ in range(repeats):
                ctx.SetTime(0.0)
                plant.SetPositionsAndVelocities(plant_ctx, cp.robot, states[k])
                sim.Initialize(params)
                t0 = time.perf_counter()
                sim.AdvanceTo(h)
                best = min(best, time.perf_counter() - t0)
            out[label].append(best)
    return {label: np.array(v) for label, v in out.items()}
