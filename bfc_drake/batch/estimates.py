"""The wall time a batch command will take, stated before its runs start (`BatchEstimate`).

The estimate adds what the user waits for, in order:

1. **Start-up, measured.** The time since the command started (imports, loading and
   checking the scenarios, the cluster's start with every worker's imports): the plan is
   stated once the cluster is up, so this part is known exactly.
2. **The runs, scheduled.** Each run costs its worker a start (the diagram's build: the
   posture, the designs, a motion's reference; cold or from the design cache), its
   simulation (simulated time × wall time per simulated second) and its folder (log,
   plots, recording). The runs go to the workers in the order they are submitted, each to
   the first worker free (as the Dask scheduler does with one task per single-threaded
   worker); the batch takes as long as its last worker. A design that the cache lacks is
   built cold by every run that starts before the first of them has stored it, and from
   the cache after.
3. **The report** the command writes after the runs (`tail_s`: the reproduce command's
   figures and report).

Where each run's costs come from, best first:

- this machine's earlier runs of the same scenario and controller (`bfc_drake.run_costs`,
  in the design cache's folder): the median of their builds (warm when the cache still
  holds the entries they used, else their cold builds), of their wall time per simulated
  second and of their folders' writing;
- earlier runs of the same kind (controller class, internal-force mode, contacts, motion);
- the constants below, measured on this project's runs (2 cores, 2 workers; `reproduce
  --quick` and the motion scenarios, docs/results/setup_time.md "Set-up time").

A local cluster with more workers than cores shares them: the simulation then slows by
workers / cores. With the cache off (`--no-cache`) there is no history and every design
is built cold.
"""

import dataclasses as dc
import statistics
import time

from bfc_drake import run_costs

# Wall time per simulated second by controller (2 workers on 2 cores), and the factor of
# a four-contact layout and of a motion.
SIM_RATE = {"BalanceForceConfig": 1.1, "BalanceForceConfig/regulated": 2.0,
            "ConstrainedBalanceForceConfig": 1.6, "HorizonBalanceForceConfig": 2.3,
            "FeetDampingConfig": 2.9, "HoldConfig": 0.8}
SIM_RATE_DEFAULT = 2.0
FOUR_CONTACT_FACTOR = 1.25
MOTION_FACTOR = 1.6
# A run's start (s): a static scenario; a motion's cold build (its reference) and warm one.
START_STATIC_S = 0.4
START_MOTION_COLD_S = 6.0  # (e) 4.2-5.0 s and its first kernels' load; (d), (f) less
START_MOTION_WARM_S = 2.5
# A worker's first run also loads the compiled kernels and warms the imports.
FIRST_RUN_S = 0.6
# A run's folder: log and plots; a recording adds per simulated second.
WRITE_S = 1.3
RECORD_WRITE_PER_SIMULATED_S = 0.8
HISTORY_RUNS = 9  # the latest records of a key whose median is used


@dc.dataclass(frozen=True)
class RunCost:
    """One run's costs on a worker (s), and where they come from."""

    design: str  # `run_costs.design_digest` of the scenario
    start_cold_s: float
    start_warm_s: float
    warm: bool  # the design cache holds this design's entries now
    simulate_s: float
    write_s: float
    from_history: bool  # the simulation's speed is this scenario's own, measured here


@dc.dataclass(frozen=True)
class BatchEstimate:
    """The parts of a batch's estimated wall time (s)."""

    elapsed_s: float  # since the command started, measured
    runs_s: float  # the schedule's span
    tail_s: float
    start_work_s: float  # worker time, summed over the runs
    simulate_work_s: float
    write_work_s: float
    runs: int
    from_history: int

    @property
    def total_s(self) -> float:
        return self.elapsed_s + self.runs_s + self.tail_s

    def describe(self) -> str:
        if self.from_history == self.runs:
            source = "costs from this machine's earlier runs of the same scenarios"
        elif self.from_history:
            source = (f"costs of {self.from_history} of the {self.runs} run(s) from this machine's earlier "
                      "runs, the others from the project's measured constants")
        else:
            source = "costs from the project's measured constants (no earlier runs here)"
        tail = f", the report about {clock(self.tail_s)}" if self.tail_s > 0 else ""
        return (f"about {clock(self.total_s)} in all: {clock(self.elapsed_s)} of start-up done, "
                f"the runs about {clock(self.runs_s)} (worker time: builds {clock(self.start_work_s)}, "
                f"simulation {clock(self.simulate_work_s)}, folders {clock(self.write_work_s)}){tail}; "
                f"{source}")


def clock(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def _median(values):
    values = [v for v in values if isinstance(v, (int, float))]
    return statistics.median(values[-HISTORY_RUNS:]) if values else None


class CostModel:
    """Run costs from the machine's history (`run_costs.load()`) or the constants."""

    def __init__(self, records=None):
        records = run_costs.load() if records is None else records
        self._memo = {}  # an atlas plans one scenario many times
        self._by_design, self._by_rate, self._by_kind = {}, {}, {}
        for r in records:
            self._by_design.setdefault(r.get("design"), []).append(r)
            self._by_rate.setdefault(r.get("rate"), []).append(r)
            self._by_kind.setdefault(r.get("kind"), []).append(r)

    def run_cost(self, scenario, controller: str | None = None, record: bool | None = None,
                 duration: float | None = None) -> RunCost:
        """The costs of running `scenario` (its `controller` label as metrics.json names it,
        None: its stabilizer's class) for `duration` (None: its own), recording or not
        (None: the scenario's `record`)."""
        key = (id(scenario), controller, record, duration)
        if key not in self._memo:
            self._memo[key] = (scenario, self._run_cost(scenario, controller, record, duration))
        return self._memo[key][1]

    def _run_cost(self, scenario, controller, record, duration) -> RunCost:
        record = scenario.record if record is None else record
        duration = scenario.duration if duration is None else duration
        design = run_costs.design_digest(scenario)
        kind = run_costs.scenario_kind(scenario)
        rate_key = f"{scenario.name}|{controller or type(scenario.stabilizer).__name__}"
        motion = scenario.motion is not None
        # The build: this design's own records, cold and warm.
        own = self._by_design.get(design, [])
        cold = _median([r["build_s"] for r in own if r.get("cache") in ("miss", "off", "none")])
        warm = _median([r["build_s"] for r in own if r.get("cache") in ("hit", "none")])
        if cold is None:
            cold = START_MOTION_COLD_S if motion else (warm or START_STATIC_S)
        if warm is None:
            warm = START_MOTION_WARM_S if motion else cold
        present = [r for r in own if r.get("cache") in ("hit", "miss") and r.get("entries")]
        is_warm = (not motion and not present) or (
            bool(present) and run_costs.entries_present(present[-1]["entries"]))
        # The simulation and the folder: this scenario's records, else its kind's.
        mine = self._by_rate.get(rate_key) or []
        pool = mine or self._by_kind.get(kind, [])
        rate = _median([r["sim_wall_s"] / r["simulated_s"] for r in pool if r.get("simulated_s", 0) > 0])
        if rate is None:
            stabilizer = type(scenario.stabilizer).__name__
            mode = getattr(scenario.internal_forces, "mode", "measured")
            rate = SIM_RATE.get(f"{stabilizer}/{mode}", SIM_RATE.get(stabilizer, SIM_RATE_DEFAULT))
            rate *= FOUR_CONTACT_FACTOR if len(scenario.contacts) > 2 else 1.0
            rate *= MOTION_FACTOR if motion else 1.0
        writes = [r for r in pool if bool(r.get("recorded")) == bool(record)]
        write = _median([r["write_s"] for r in writes])
        if write is None:
            write = WRITE_S + (RECORD_WRITE_PER_SIMULATED_S * duration if record else 0.0)
        elif record:  # a recording's writing grows with its length
            per_s = _median([r["write_s"] / r["simulated_s"] for r in writes if r.get("simulated_s", 0) > 0])
            write = per_s * duration if per_s else write
        return RunCost(design, cold, warm, is_warm, rate * duration, write, bool(mine))


def schedule(costs: list[RunCost], workers: int, first_run_s: float = FIRST_RUN_S) -> tuple[float, float]:
    """(span, worker time of the starts): the runs in order, each on the first free worker;
    a design missing from the cache is cold for every run that starts before the first
    of them has stored it."""
    workers = max(1, workers)
    free = [0.0] * workers
    fresh = [True] * workers
    stored_at: dict[str, float] = {}
    start_work = 0.0
    for c in costs:
        w = min(range(workers), key=lambda k: free[k])
        t = free[w]
        warm = c.warm or stored_at.get(c.design, float("inf")) <= t
        start = (c.start_warm_s if warm else c.start_cold_s) + (first_run_s if fresh[w] else 0.0)
        if not warm:
            stored_at[c.design] = min(stored_at.get(c.design, float("inf")), t + start)
        fresh[w] = False
        start_work += start
        free[w] = t + start + c.simulate_s + c.write_s
    return max(free), start_work


def estimate(costs: list[RunCost], workers: int, elapsed_s: float, tail_s: float = 0.0,
             cores: int | None = None) -> BatchEstimate:
    """The batch's estimate: `costs` in submission order on `workers` (a local cluster's
    simulation slowed by workers / `cores` when there are more workers than cores)."""
    share = max(1.0, workers / cores) if cores else 1.0
    slowed = [dc.replace(c, simulate_s=c.simulate_s * share) for c in costs]
    span, start_work = schedule(slowed, workers)
    return BatchEstimate(elapsed_s, span, tail_s, start_work, sum(c.simulate_s for c in slowed),
                         sum(c.write_s for c in slowed), len(costs), sum(c.from_history for c in costs))


def command_elapsed_s() -> float:
    """Seconds since the command started: since the package's import, the command line's
    first step (`bfc_drake.IMPORTED_AT`)."""
    import bfc_drake

    return time.perf_counter() - bfc_drake.IMPORTED_AT
