"""The batch runner: scenario tasks on Dask distributed.

`BatchCluster` is where the tasks run: by default a `LocalCluster` of one
single-threaded worker process per core (`workers=N` to change), or a running
cluster at `scheduler="tcp://HOST:PORT"` (`dask scheduler` and `dask worker`, or
dask-jobqueue on SLURM; docs/batches.md). `Batch` submits tasks to it
and hands back their `TaskResult`s as they finish, with a progress bar on stderr;
`run_tasks` runs a fixed list, `run_serially` the same list in this process (for
the speed-up of `bfc-drake batch --bench`).

Failures are contained: a task that raises, a run stopped at its wall-time limit
(`timeout`) and a worker that dies under a task are results with their own status
(`tasks.STATUSES`), and the batch goes on. A local cluster does not retry a task
whose worker died (`distributed.scheduler.allowed-failures: 0`); a remote one
follows its own configuration and reports the death once its retries are spent.

A signal (`bfc_drake.loop.interrupt`) ends a batch with what is on disk: the tasks that
finished are results as usual, the runs in progress stop at their next step (their
workers are told, as the signal would; their folders are written as interrupted),
the others are cancelled, and a cancelled task whose folder holds a run of this batch
(its `metrics.json` written since the batch started) is reported as that run.

Before any run starts, each task's folder that exists is cleared of what a run owns
(`plan_tasks`): an earlier batch's run there (another duration, another `--set`) would
otherwise still say `completed: true` in a folder this batch's summary calls cancelled.
A folder a cancelled task names thus holds no run at all.
"""

import asyncio
import collections
import json
import logging
import re
import signal
import socket
import struct
import sys
import time
import uuid
import warnings
from pathlib import Path

from bfc_drake.batch.limits import available_cores, default_workers  # noqa: F401 - runner.available_cores kept
from bfc_drake.batch.tasks import (
    STATUS_CANCELLED,
    STATUS_DONE,
    STATUS_RAISED,
    STATUS_TIMED_OUT,
    STATUS_WORKER_DIED,
    ScenarioTask,
    TaskResult,
    run_scenario_task,
    warm_up,
)
from bfc_drake.loop import interrupt

# `dask scheduler` prints its address as tcp://HOST:PORT; Dask also takes tls://, ws://, wss://.
SCHEDULER_ADDRESS = re.compile(r"(tcp|tls|ws|wss)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(\d{1,5})")
CONNECT_TIMEOUT_S = 10.0
POLL_S = 0.2
STOP_WAIT_S = 60.0  # a run told to stop writes its folder (log, plots, recording) within this
CLOCK_SLACK_S = 1.0  # file times may lag the clock (coarse timestamps, another machine's clock)
HANDSHAKE_MAX_BYTES = 2**20  # a Dask handshake is a few hundred bytes


class BatchSetupError(ValueError):
    """The cluster cannot be had (a bad or unreachable scheduler address, no workers)."""


def check_scheduler_address(address: str) -> str:
    """`tcp://HOST:PORT` (or tls://, ws://, wss://), the port in 1..65535; else BatchSetupError."""
    m = SCHEDULER_ADDRESS.fullmatch(address or "")
    if m is None:
        raise BatchSetupError(f"not a scheduler address (expected tcp://HOST:PORT): {address!r}")
    if not 1 <= int(m.group(3)) <= 65535:
        raise BatchSetupError(f"port {m.group(3)} out of range 1-65535: {address!r}")
    return address


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Raise `BatchSetupError` unless a Dask scheduler answers at `address` within `timeout`.

    The TCP connection is retried until then (a scheduler may be starting). On `tcp://`,
    a Dask server sends its handshake as soon as a connection opens, a message that
    starts with its length (8 bytes, little-endian); anything else there (an HTTP server
    waits for a request, an SSH server greets in text) is not a scheduler. Dask's own
    client would read such a reply's first bytes as a length and wait or allocate
    without bound.
    """
    m = SCHEDULER_ADDRESS.fullmatch(check_scheduler_address(address))
    scheme, host, port = m.group(1), m.group(2).strip("[]"), int(m.group(3))
    deadline = time.monotonic() + timeout
    sock, error = None, None
    while sock is None:
        try:
            sock = socket.create_connection((host, port), timeout=max(0.1, deadline - time.monotonic()))
        except socket.gaierror as e:
            raise BatchSetupError(f"cannot connect to the scheduler at {address}: unknown host "
                                  f"{host!r} ({e.strerror})") from None
        except OSError as e:
            error = e
            if time.monotonic() + 0.2 >= deadline:
                raise BatchSetupError(
                    f"cannot connect to the scheduler at {address} within {timeout:g} s "
                    f"({type(error).__name__}: {' '.join(str(error).split())})") from None
            time.sleep(0.2)
    with sock:
        if scheme != "tcp":  # tls://, ws://: the handshake is Dask's own to check
            return
        data = b""
        try:
            while len(data) < 8:
                sock.settimeout(max(0.01, deadline - time.monotonic()))
                chunk = sock.recv(8 - len(data))
                if not chunk:
                    break
                data += chunk
        except (TimeoutError, OSError):
            pass
    where = f"what answers at {address} is not a Dask scheduler"
    if not data:
        raise BatchSetupError(f"{where}: it accepted the connection but sent no Dask handshake within "
                              f"{timeout:g} s")
    length = struct.unpack("<Q", data)[0] if len(data) == 8 else 0
    if not 0 < length <= HANDSHAKE_MAX_BYTES:
        raise BatchSetupError(f"{where}: it sent {data[:8]!r}, not a Dask handshake")


def _quiet_dask_logs():
    for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker",
                 "distributed.core", "distributed.comm", "distributed.client"):
        logging.getLogger(name).setLevel(logging.ERROR)


class BatchCluster:
    """A Dask client on a local cluster or a running one; use as a context manager.

    Args:
        workers: local worker processes (one thread each); None = one per core.
            Ignored with `scheduler`.
        scheduler: address of a running scheduler, `tcp://HOST:PORT`.
        connect_timeout: seconds to reach the scheduler and find a worker there.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 connect_timeout: float = CONNECT_TIMEOUT_S):
        self.workers = workers
        self.scheduler = scheduler
        self.connect_timeout = connect_timeout
        self.cluster = None
        self.client = None
        self.start_time_s = None

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.close()

    def start(self) -> None:
        import dask
        from distributed import Client, LocalCluster

        _quiet_dask_logs()
        t0 = time.perf_counter()
        if self.scheduler is not None:
            probe_scheduler(self.scheduler, self.connect_timeout)
            try:
                self.client = Client(self.scheduler, timeout=f"{self.connect_timeout}s",
                                     set_as_default=False)
            except Exception as e:  # noqa: BLE001 - whatever Dask's connection raises (OSError, MemoryError)
                raise BatchSetupError(
                    f"cannot connect to the scheduler at {self.scheduler} within "
                    f"{self.connect_timeout:g} s ({type(e).__name__}: {' '.join(str(e).split())})"
                ) from None
            try:
                self.client.wait_for_workers(1, timeout=self.connect_timeout)
            except (TimeoutError, OSError):
                self.close()
                raise BatchSetupError(f"the scheduler at {self.scheduler} has no workers "
                                      f"(waited {self.connect_timeout:g} s)") from None
        else:
            n = self.workers or default_workers()
            dask.config.set({
                # A worker that dies under a run is reported, not retried on another one.
                "distributed.scheduler.allowed-failures": 0,
                # One task per single-threaded worker at a time: none waits behind another.
                "distributed.scheduler.worker-saturation": 1.0,
            })
            # The scheduler's HTTP endpoint (health, metrics) moves to a free port if 8787 is
            # taken (another cluster on this machine): not worth a warning.
            warnings.filterwarnings("ignore", message="Port 8787 is already in use")
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                        dashboard_address=None, silence_logs=logging.CRITICAL,
                                        memory_limit=0, scheduler_kwargs={"dashboard": False})
            self.client = Client(self.cluster, set_as_default=False)
        # Every worker imports the simulation before the first task (a remote worker
        # without the package fails here, with its own message).
        try:
            self.client.run(warm_up, self.is_local)
        except Exception as e:  # noqa: BLE001 - the worker's error, reported as setup
            self.close()
            raise BatchSetupError(f"the workers cannot import bfc_drake: {type(e).__name__}: {e}") from None
        self.start_time_s = time.perf_counter() - t0

    def close(self) -> None:
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # noqa: BLE001 - closing is best effort
                    pass
        self.client = self.cluster = None

    @property
    def is_local(self) -> bool:
        return self.cluster is not None

    @property
    def n_workers(self) -> int:
        return len(self.client.scheduler_info(n_workers=-1)["workers"]) if self.client else 0

    def describe(self) -> str:
        where = self.scheduler or "local cluster"
        return f"{where}, {self.n_workers} worker(s)"


def _task_on_worker(task_function, task: ScenarioTask) -> TaskResult:
    """The task as it runs on a worker: its result tagged with the worker's address."""
    result = task_function(task)
    try:
        from distributed import get_worker

        result.worker = get_worker().address
    except ValueError:  # not on a worker
        pass
    return result


def _failed(task: ScenarioTask, status: str, error: str) -> TaskResult:
    return TaskResult(task.key, status, None, task.out_dir, error, info=dict(task.info))


def clear_earlier_run(folder) -> None:
    """Remove from `folder`, if it exists, what a run owns (`loop.simulate.prepare_run_folder`:
    `scenario.yaml`, `metrics.json`, `log.npz`, `recording.html`, `plots/`; anything else
    stays). A folder that cannot be cleared is left to its run, whose write then fails and
    says why."""
    folder = Path(folder)
    try:
        if not folder.exists():
            return  # nothing to clear; the run creates it
        from bfc_drake.loop.simulate import prepare_run_folder  # noqa: PLC0415 - pydrake: only to clear

        prepare_run_folder(folder)
    except OSError:
        pass


def plan_tasks(tasks, planned: set | None = None) -> None:
    """Before any of `tasks` runs: clear each one's folder of an earlier run (`clear_earlier_run`),
    so that none looks finished unless this batch finishes it. `planned`, if given, holds the
    folders already cleared (each is cleared once, before its run) and collects these."""
    for task in tasks:
        if task.out_dir and (planned is None or task.out_dir not in planned):
            clear_earlier_run(task.out_dir)
            if planned is not None:
                planned.add(task.out_dir)


def result_on_disk(task: ScenarioTask, since: float) -> TaskResult | None:
    """The run of `task` in its folder, if it is one of this batch: its `metrics.json`
    written at or after `since` (the batch's start, `time.time()`; `CLOCK_SLACK_S`
    allowed). A task cancelled while its run went on is reported as that run."""
    if not task.out_dir:
        return None
    path = Path(task.out_dir) / "metrics.json"
    try:
        if path.stat().st_mtime < since - CLOCK_SLACK_S:
            return None  # an earlier run's
        metrics = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(metrics, dict):
        return None
    status = STATUS_TIMED_OUT if metrics.get("timed_out") else STATUS_DONE
    return TaskResult(task.key, status, metrics, task.out_dir, metrics.get("error"), info=dict(task.info))


async def _stop_runs_on_worker(keys, signum: int, wait_s: float, dask_worker=None) -> list[str]:
    """On a worker (`Client.run`): when the tasks it is running are all of `keys`, stop
    their runs as `signum` would (`bfc_drake.loop.interrupt`: the run stops at its next step
    and writes its folder), and wait until they have ended, at most `wait_s`. A worker
    running another client's task is left alone. Returns the keys it stopped."""
    from bfc_drake.loop import interrupt

    def running():
        return {ts.key for ts in dask_worker.state.all_running_tasks}

    ours = running()
    if not ours or not ours <= set(keys):
        return []
    restore = interrupt.install()
    try:
        if interrupt.requested() is None:  # the signal did not reach this worker itself
            signal.raise_signal(signum)
        deadline = time.monotonic() + wait_s
        while running() & ours and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
    finally:
        restore()
    return sorted(ours)


class Progress:
    """done / total, stood / fell / failed, elapsed and ETA, on stderr (tqdm)."""

    def __init__(self, total: int, desc: str, enabled: bool = True):
        from tqdm import tqdm

        self.counts = collections.Counter()
        self.bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr, disable=not enabled,
                        dynamic_ncols=True, mininterval=0.5, smoothing=0.1)

    def add_total(self, n: int) -> None:
        self.bar.total += n
        self.bar.refresh()

    def done(self, result: TaskResult) -> None:
        self.counts[result.verdict] += 1
        failed = sum(v for k, v in self.counts.items() if k not in ("stood", "fell"))
        self.bar.set_postfix_str(f"stood {self.counts['stood']}, fell {self.counts['fell']}, "
                                 f"failures {failed}", refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


class Batch:
    """Tasks submitted to a cluster, their results as they finish.

    More tasks can be submitted while iterating (the atlas's bisection does).
    `task_function(task) -> TaskResult` runs on the workers (default
    `run_scenario_task`); it must be importable there.
    """

    def __init__(self, cluster: BatchCluster, task_function=run_scenario_task, total: int = 0,
                 desc: str = "runs", progress: bool = True):
        from distributed import as_completed

        self.client = cluster.client
        self.task_function = task_function
        self.progress = Progress(total, desc, progress)
        self._tasks = {}
        self._completed = as_completed([], loop=self.client.loop, with_results=False)
        self._held = []  # submitted after a signal: not run
        self._planned = set()  # the run folders cleared of earlier runs (`plan`)
        self.interrupted = False
        self.started_at = time.time()  # the wall clock's: a run folder's files are dated by it

    def plan(self, tasks) -> None:
        """Clear the folders of `tasks` of earlier runs (`plan_tasks`) before any is submitted;
        `submit` plans a task not planned here (an atlas's probe, when it is asked for)."""
        plan_tasks(tasks, self._planned)

    def submit(self, task: ScenarioTask, count_in_total: bool = False) -> None:
        """Run `task` on the cluster (its folder cleared of an earlier run first, if `plan` did
        not); after a signal it is not run (its result: cancelled)."""
        self.plan([task])
        if self.interrupted:
            self._held.append(task)
            if count_in_total:
                self.progress.add_total(1)
            return
        future = self.client.submit(_task_on_worker, self.task_function, task, pure=False,
                                    key=f"{task.key}-{uuid.uuid4().hex[:8]}")
        self._tasks[future.key] = (future, task)
        self._completed.add(future)
        if count_in_total:
            self.progress.add_total(1)

    def _result(self, future) -> TaskResult:
        from distributed import KilledWorker

        _, task = self._tasks.pop(future.key)
        try:
            if future.status == "cancelled":
                return result_on_disk(task, self.started_at) or _failed(task, STATUS_CANCELLED, "cancelled")
            try:
                return future.result()
            except KilledWorker as e:
                return _failed(task, STATUS_WORKER_DIED, f"the worker running it died ({e})")
            except Exception as e:  # noqa: BLE001 - the task's own exception, as a result
                return _failed(task, STATUS_RAISED, f"{type(e).__name__}: {' '.join(str(e).split())}")
        finally:
            # Its result is taken: the scheduler must forget it now. A key still wanted
            # when the worker holding it dies is computed again, and the run again, into
            # the same folder, after its first result was reported.
            future.release()

    def stop(self, signum: int) -> None:
        """After a signal: cancel the tasks not finished, stop the runs in progress (their
        workers told as the signal would, when only this batch's tasks run on them) and
        wait until they have written their folders. Finished tasks keep their results."""
        self.interrupted = True
        pending = [f for f, _ in self._tasks.values() if f.status == "pending"]
        if pending:
            self.client.cancel(pending)
            try:
                self.client.run(_stop_runs_on_worker, [f.key for f in pending], int(signum), STOP_WAIT_S,
                                on_error="ignore")
            except Exception:  # noqa: BLE001 - best effort: a worker gone has no run to stop
                pass

    def results(self):
        """Yield each TaskResult as its task finishes, until none is left. A signal
        (`bfc_drake.loop.interrupt`) ends the batch (`stop`): what was not run comes back
        `cancelled`, a run stopped or finished meanwhile as what its folder holds."""
        try:
            while not self._completed.is_empty() or self._held:
                if interrupt.requested() is not None and not self.interrupted:
                    self.stop(interrupt.requested())
                while self._held:
                    result = _failed(self._held.pop(0), STATUS_CANCELLED, "cancelled")
                    self.progress.done(result)
                    yield result
                if self._completed.is_empty():
                    continue
                if not self._completed.has_ready():
                    time.sleep(POLL_S)
                    continue
                for future in self._completed.next_batch(block=False):
                    result = self._result(future)
                    self.progress.done(result)
                    yield result
        finally:
            self.progress.close()


def run_tasks(tasks: list[ScenarioTask], cluster: BatchCluster, task_function=run_scenario_task,
              progress: bool = True, desc: str = "runs") -> list[TaskResult]:
    """Run `tasks` on `cluster`; their results in the order of `tasks`."""
    batch = Batch(cluster, task_function, total=len(tasks), desc=desc, progress=progress)
    batch.plan(tasks)
    for task in tasks:
        batch.submit(task)
    by_key = {r.key: r for r in batch.results()}
    return [by_key[t.key] for t in tasks]


def run_serially(tasks: list[ScenarioTask], task_function=run_scenario_task,
                 progress: bool = True, desc: str = "serial") -> list[TaskResult]:
    """The same tasks one after the other in this process (the speed-up's reference), their
    folders cleared of earlier runs first (`plan_tasks`)."""
    plan_tasks(tasks)
    bar = Progress(len(tasks), desc, progress)
    results = []
    try:
        for task in tasks:
            if interrupt.requested() is not None:
                results.append(_failed(task, STATUS_CANCELLED, "cancelled"))
                continue
            try:
                results.append(task_function(task))
            except Exception as e:  # noqa: BLE001 - as a batch task's
                results.append(_failed(task, STATUS_RAISED,
                                       f"{type(e).__name__}: {' '.join(str(e).split())}"))
            bar.done(results[-1])
    finally:
        bar.close()
    return results


def summarize(results: list[TaskResult]) -> dict:
    """Counts by status and verdict, and every task that did not end in a run that stood."""
    problems = [{"key": r.key, "status": r.status, "verdict": r.verdict, "error": r.error,
                 "run_dir": r.run_dir}
                for r in results if r.status != STATUS_DONE or r.verdict != "stood"]
    return {
        "tasks": len(results),
        "by_status": dict(collections.Counter(r.status for r in results)),
        "by_verdict": dict(collections.Counter(r.verdict for r in results)),
        "not_stood": problems,
    }


def summary_lines(summary: dict) -> list[str]:
    """The summary as text: one line of counts, then one line per task that did not stand."""
    counts = ", ".join(f"{v} {k}" for k, v in sorted(summary["by_verdict"].items()))
    lines = [f"batch: {summary['tasks']} task(s): {counts}"]
    for p in summary["not_stood"]:
        what = p["verdict"] if p["status"] == STATUS_DONE else p["status"]
        line = f"  {p['key']}: {what}"
        if p["error"] and (p["status"] in (STATUS_RAISED, STATUS_WORKER_DIED) or p["verdict"] == "error"):
            line += f" ({p['error']})"
        lines.append(line)
    return lines

