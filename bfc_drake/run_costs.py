"""What this machine's runs cost: a small history, beside the design cache, that the batch
commands' estimates read (`bfc_drake.batch.estimates`).

Each finished run (`bfc-drake run`, a batch's task, in any process) appends one JSON line
to `run_costs.jsonl` in the design cache's folder (`design_cache.cache_dir()`):

- `design`: a digest of the scenario without the fields that do not change its build
  (duration, recording, pushes, the monitor's limits), so that a shortened or pushed run
  of a scenario shares its build's record;
- `rate`: the scenario's name and its controller, whose simulation speed it records;
  `kind`: the controller's class, the number of contacts and whether it moves (the
  fallback of a scenario never run);
- `cache`: `hit` (every design loaded from the cache), `miss` (one built), `off` (the
  cache off) or `none` (nothing cached: a static scenario), and `entries`, the cache
  files its build used, whose presence says later whether a rerun is warm;
- the costs: `build_s` (the diagram's build), `simulated_s` and `sim_wall_s` (the
  simulation), `write_s` (the run folder: log, plots, recording).

A line is written with one `write` on a file opened for appending (atomic on POSIX for
lines shorter than PIPE_BUF, 4096 bytes), so batch workers that finish together do not
interleave. Lines that do not parse are skipped; past `MAX_LINES` the file keeps its
newest half. With the cache off (`--no-cache`) nothing is written, and the history is
not read either: the estimates then use the project's measured constants.
"""

import dataclasses as dc
import hashlib
import json
import os
import time
from pathlib import Path

from bfc_drake import design_cache

FILE_NAME = "run_costs.jsonl"
VERSION = 1
MAX_LINES = 4000  # past this, the newest half is kept
MAX_LINE_BYTES = 4000  # below PIPE_BUF: one write is one whole line
# Fields of a scenario that do not change its build.
NOT_IN_BUILD = ("duration", "record", "pushes", "monitor", "name")


def history_path() -> Path | None:
    """`run_costs.jsonl` in the design cache's folder; None with the cache off."""
    folder = design_cache.cache_dir()
    return None if folder is None else folder / FILE_NAME


def _plain(value):
    """A dataclass tree as JSON-able data, each dataclass with its class's name (a union
    field's type is part of the value)."""
    if dc.is_dataclass(value) and not isinstance(value, type):
        return {"__type__": type(value).__name__,
                **{f.name: _plain(getattr(value, f.name)) for f in dc.fields(value)}}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def design_digest(scenario) -> str:
    """A digest of a scenario (a dataclass) without the fields that do not change its build
    (`NOT_IN_BUILD`)."""
    kept = {f.name: _plain(getattr(scenario, f.name)) for f in dc.fields(scenario)
            if f.name not in NOT_IN_BUILD}
    text = json.dumps(kept, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def scenario_kind(scenario) -> str:
    """What sets a scenario's simulation speed when it has no history of its own: its
    controller's class, its internal-force mode, its number of contacts, whether it moves
    (e.g. `BalanceForceConfig/regulated/2/static`)."""
    mode = getattr(getattr(scenario, "internal_forces", None), "mode", "-")
    motion = "motion" if getattr(scenario, "motion", None) is not None else "static"
    return f"{type(scenario.stabilizer).__name__}/{mode}/{len(scenario.contacts)}/{motion}"


def record(entry: dict) -> None:
    """Append `entry` (with the version and the time) to the history; best effort: a
    history that cannot be written costs nothing but its line."""
    path = history_path()
    if path is None:
        return
    line = json.dumps({"v": VERSION, "time": time.time(), **entry}, sort_keys=True, default=str)
    if len(line) + 1 > MAX_LINE_BYTES:
        entry = dict(entry, entries=[])  # a record too long to append atomically: no entries
        line = json.dumps({"v": VERSION, "time": time.time(), **entry}, sort_keys=True, default=str)
        if len(line) + 1 > MAX_LINE_BYTES:
            return
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o600)
        try:
            os.write(fd, (line + "\n").encode())
            size = os.fstat(fd).st_size
        finally:
            os.close(fd)
        if size > MAX_LINES * 400:  # roughly MAX_LINES lines: trim by count
            _trim(path)
    except OSError:
        pass


def _trim(path: Path) -> None:
    """Keep the newest half of the lines when there are more than `MAX_LINES` (a temporary
    file renamed over the history: a concurrent append may be lost, never half-written)."""
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError):
        return
    if len(lines) <= MAX_LINES:
        return
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text("\n".join(lines[-MAX_LINES // 2:]) + "\n")
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass


def load() -> list[dict]:
    """The history's records, oldest first (lines that do not parse, or of another
    version, skipped); [] with the cache off or no history yet."""
    path = history_path()
    if path is None:
        return []
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return []
    out = []
    for line in text.splitlines():
        try:
            r = json.loads(line)
        except ValueError:
            continue
        if _well_formed(r):
            out.append(r)
    return out


_TEXT_FIELDS = ("design", "rate", "kind", "cache")
_COST_FIELDS = ("build_s", "simulated_s", "sim_wall_s", "write_s")


def _well_formed(r) -> bool:
    """A record of this version whose keys are text and whose costs are finite numbers
    ≥ 0 (a line edited or damaged into another shape is skipped like one that does not
    parse)."""
    if not isinstance(r, dict) or r.get("v") != VERSION:
        return False
    if not all(isinstance(r.get(k), str) for k in _TEXT_FIELDS):
        return False
    for k in _COST_FIELDS:
        x = r.get(k)
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not 0.0 <= x < float("inf"):
            return False
    entries = r.get("entries", [])
    return isinstance(entries, list) and all(isinstance(e, str) for e in entries)


def entries_present(names) -> bool:
    """Whether every named design cache entry is in the cache's folder now."""
    folder = design_cache.cache_dir()
    return folder is not None and all((folder / n).is_file() for n in names)
