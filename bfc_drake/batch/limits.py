"""What a batch may ask of this machine, and what it will take: checked before any work.

A batch's work grows with numbers the command line gives (`--workers`, the atlas's
`--resolution` and `--directions`, the number of scenarios), so each is bounded by
what it costs, and a batch states its size before it starts (`plan_line`).

The costs are measured on this project's runs (2 cores, Dask 2026.11, under a load
average of about 2.5 from other work):

- a local worker process (`runner.BatchCluster`: one thread, pydrake and the
  simulation imported) holds 245 MiB once started and 370-460 MiB after a run of
  the paper's scenarios, (c) recorded for 5 s the largest: `WORKER_MEMORY_BYTES`;
- what a batch's runs take is estimated by `estimates` (from this machine's earlier
  runs, else measured constants).
"""

import math
import os

MAX_WORKERS = 1024
WORKERS_PER_CORE = 4  # single-threaded workers: more only share the cores (and each costs its memory)
WORKER_MEMORY_BYTES = 500 * 2**20  # the measured 460 MiB peak, rounded up
MAX_PLANNED_RUNS = 10_000  # runs one command may plan (an atlas: cells x bisection steps)
MAX_BISECTION_STEPS = 20  # probes per atlas cell: the bracket split 2^20 times, 1e-6 of it


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def memory_available() -> int | None:
    """Bytes of memory available to new processes (/proc/meminfo's MemAvailable; else the
    free physical pages), or None when the system does not say."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def _gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB"


def max_local_workers() -> tuple[int, str]:
    """The most local workers this machine can hold, and why (for messages)."""
    cores = available_cores()
    bound, why = min(MAX_WORKERS, WORKERS_PER_CORE * cores), (
        f"{WORKERS_PER_CORE} per core on {cores} core(s)")
    available = memory_available()
    if available is not None:
        by_memory = int(available // WORKER_MEMORY_BYTES)
        why += (f"; {_gib(available)} of memory available, a worker takes up to "
                f"{WORKER_MEMORY_BYTES // 2**20} MiB: room for {by_memory}")
        bound = min(bound, by_memory)
    return bound, why


def default_workers() -> int:
    """One per core, as many as the memory holds (at least one)."""
    return max(1, min(available_cores(), max_local_workers()[0]))


def check_workers(label: str, workers: int) -> None:
    """`--workers`: 1 to `MAX_WORKERS`, and no more than this machine holds (`max_local_workers`)."""
    from bfc_drake.config.errors import ScenarioError

    if not 1 <= workers <= MAX_WORKERS:
        raise ScenarioError(f"{label}: field '--workers': must lie in 1-{MAX_WORKERS}, got {workers}")
    bound, why = max_local_workers()
    if workers > bound:
        raise ScenarioError(f"{label}: field '--workers': at most {max(bound, 0)} on this machine "
                            f"({why}), got {workers}")


def check_planned_runs(label: str, option: str, runs: int, what: str) -> None:
    """At most `MAX_PLANNED_RUNS` runs; `what` says how `runs` came about."""
    from bfc_drake.config.errors import ScenarioError

    if runs > MAX_PLANNED_RUNS:
        raise ScenarioError(f"{label}: field '{option}': plans {runs} runs ({what}); at most "
                            f"{MAX_PLANNED_RUNS} per command")


def bisection_steps(max_push: float, resolution: float) -> int:
    """Probes of one atlas cell at most: ceil(log2(max_push / resolution)), computed on
    logarithms (the ratio of extreme floats overflows)."""
    if not (max_push > 0 and resolution > 0):
        return 0
    ratio_log2 = math.log2(max_push) - math.log2(resolution)
    return max(0, math.ceil(ratio_log2 - 1e-12))


def plan_line(command: str, durations, workers: int, at_most: bool = False, estimate=None) -> str:
    """One line: the runs planned, their simulated time and, given one, the estimated wall
    time (`estimates.BatchEstimate`)."""
    durations = list(durations)
    runs = len(durations)
    simulated = sum(durations)
    up_to = "up to " if at_most else ""
    line = f"{command}: {up_to}{runs} run(s), {simulated:g} s simulated on {workers} worker(s)"
    return line if estimate is None else f"{line}; {estimate.describe()}"
