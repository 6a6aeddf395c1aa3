"""An on-disk cache of what a run designs from its scenario alone (`cached`).

A motion's reference (its integration along the path, its gains and tables: 1–5 s cold for
scenarios (d), (e) and (f)) and the MPC's per-phase horizon QPs depend only on the
scenario's values and on this package's code. `cached(kind, inputs, build)` returns
`build()`'s result, stored on first use and loaded (pickle, milliseconds) afterwards.

Safety:
- **Key.** SHA-256 of the entry's kind, the package's version, the package's own files
  (every `.py` file, the models and the robot presets: a changed line of code, model or
  preset invalidates every entry) and the pickled `inputs`, which the caller makes
  exactly what `build` reads. A changed input therefore never meets an old entry: it has
  another key.
- **Integrity.** An entry is a header (a magic, its key, the payload's length and
  SHA-256) and the payload. A truncated, corrupt or foreign file is not loaded: a warning
  on stderr, then the result is rebuilt and the entry rewritten.
- **Concurrency.** An entry is written to a temporary file in the cache's folder, then
  renamed over its name (`os.replace`, atomic on POSIX): two processes that write one
  entry write the same bytes, and a reader sees a whole entry or none.
- **Size.** After a write, the oldest entries (by last use) beyond `MAX_BYTES` are removed.

Location: `$BFC_DRAKE_CACHE_DIR`, else `$XDG_CACHE_HOME/bfc_drake`, else
`~/.cache/bfc_drake`. `BFC_DRAKE_CACHE_DIR=off` (the command line's `--no-cache` sets it,
before a batch's local workers start, so that they inherit it) builds everything afresh
and stores nothing. Batch workers on this machine share the folder; a remote worker
uses its own machine's.

The cache is the user's own: its files are pickles, which load code, so the folder is
created private (0700) and a cache shared with other users is not supported.
"""

import contextlib
import functools
import hashlib
import os
import pickle
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

ENV_VAR = "BFC_DRAKE_CACHE_DIR"
DISABLED = ("off", "0", "false", "no", "none")
MAX_BYTES = 2 * 1024**3  # the entries kept: the oldest beyond this are removed
_MAGIC = b"BFCDRAKE-CACHE-1\n"
_HEADER = len(_MAGIC) + 32 + 8 + 32  # magic, key, payload length, payload SHA-256
_PACKAGE = Path(__file__).resolve().parent

# What this process did (`stats()`): loads, stores, misses, rebuilt corrupt entries.
_stats = {"hits": 0, "misses": 0, "stores": 0, "corrupt": 0, "load_s": 0.0, "build_s": 0.0}
_entries_used: list[str] = []  # the entries' file names this process loaded or stored, in order


def cache_dir() -> Path | None:
    """The cache's folder, or None where the cache is off (module docstring)."""
    value = os.environ.get(ENV_VAR)
    if value is not None and value.strip().lower() in DISABLED:
        return None
    if value:
        return Path(value).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "bfc_drake"


def disable() -> None:
    """Turn the cache off for this process and the processes it starts (`--no-cache`)."""
    os.environ[ENV_VAR] = "off"


def stats() -> dict:
    """This process's cache counts and times (`hits`, `misses`, `stores`, `corrupt`,
    `load_s`, `build_s`)."""
    return dict(_stats)


def entries_used() -> list[str]:
    """The file names (in `cache_dir()`) of the entries this process loaded or stored, in
    order (a run's cost record keeps those of its build: `run_costs`)."""
    return list(_entries_used)


@functools.cache
def code_fingerprint() -> bytes:
    """SHA-256 of the package's version and of its files (sources, models and robot presets),
    in a fixed order: any change of code, model or preset gives every entry a new key."""
    h = hashlib.sha256()
    try:
        h.update(metadata.version("bfc_drake").encode())
    except metadata.PackageNotFoundError:
        h.update(b"unversioned")
    files = sorted(p for p in _PACKAGE.rglob("*")
                   if p.is_file() and (p.suffix == ".py"
                                       or {"models", "robots"} & set(p.relative_to(_PACKAGE).parts))
                   and "__pycache__" not in p.parts)
    for p in files:
        h.update(str(p.relative_to(_PACKAGE)).encode() + b"\0")
        h.update(hashlib.sha256(p.read_bytes()).digest())
    return h.digest()


def entry_key(kind: str, inputs) -> bytes:
    """The key of an entry: SHA-256 of its kind, the code's fingerprint and its inputs."""
    h = hashlib.sha256()
    h.update(kind.encode() + b"\0")
    h.update(code_fingerprint())
    h.update(pickle.dumps(inputs, protocol=5))
    return h.digest()


def cached(kind: str, inputs, build):
    """`build()`'s result for `inputs`, from the cache where it holds it (module docstring).

    `kind` names the entry's family (a file-name prefix: `[a-z_]+`); `inputs` is
    everything `build` depends on besides the package's code, picklable. With the cache
    off, or when the folder cannot be written, this is `build()`.
    """
    folder = cache_dir()
    if folder is None:
        return _build(build)
    key = entry_key(kind, inputs)
    path = folder / f"{kind}-{key.hex()[:40]}.pkl"
    t0 = time.perf_counter()
    value, found = _load(path, key)
    _entries_used.append(path.name)
    if found:
        _stats["hits"] += 1
        _stats["load_s"] += time.perf_counter() - t0
        return value
    _stats["misses"] += 1
    value = _build(build)
    _store(folder, path, key, value)
    return value


def _build(build):
    t0 = time.perf_counter()
    try:
        return build()
    finally:
        _stats["build_s"] += time.perf_counter() - t0


def _warn(message: str) -> None:
    print(f"warning: design cache: {message}", file=sys.stderr, flush=True)


def _load(path: Path, key: bytes):
    """(value, True) from a whole entry of `key` at `path`; (None, False) if there is none,
    or if it is damaged (with a warning)."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        return None, False
    except OSError as e:
        _warn(f"cannot read {path} ({e.strerror}); building afresh")
        return None, False
    head, payload = data[:_HEADER], data[_HEADER:]
    magic, stored_key = head[:len(_MAGIC)], head[len(_MAGIC):len(_MAGIC) + 32]
    length = int.from_bytes(head[len(_MAGIC) + 32:len(_MAGIC) + 40], "little") if len(head) == _HEADER else -1
    digest = head[len(_MAGIC) + 40:]
    if (magic != _MAGIC or stored_key != key or length != len(payload)
            or hashlib.sha256(payload).digest() != digest):
        _stats["corrupt"] += 1
        _warn(f"{path.name} is truncated or corrupt; rebuilding it")
        return None, False
    try:
        value = pickle.loads(payload)
    except Exception as e:  # noqa: BLE001 - a damaged entry is rebuilt, whatever broke
        _stats["corrupt"] += 1
        _warn(f"{path.name} does not load ({type(e).__name__}: {e}); rebuilding it")
        return None, False
    try:
        os.utime(path)  # its last use, for the eviction
    except OSError:
        pass
    return value, True


def _store(folder: Path, path: Path, key: bytes, value) -> None:
    """Write the entry atomically (a temporary file, then `os.replace`); a cache that cannot
    be written costs a warning, never the run."""
    try:
        payload = pickle.dumps(value, protocol=5)
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        header = _MAGIC + key + len(payload).to_bytes(8, "little") + hashlib.sha256(payload).digest()
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(header)
                f.write(payload)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
        _stats["stores"] += 1
        _evict(folder)
    except (OSError, pickle.PicklingError, TypeError, AttributeError) as e:
        _warn(f"cannot store {path.name} in {folder} ({type(e).__name__}: {e}); the run goes on")


def _evict(folder: Path, max_bytes: int = MAX_BYTES) -> None:
    """Remove the least recently used entries beyond `max_bytes` (and temporary files an
    interrupted writer left, after an hour)."""
    entries = []
    now = time.time()
    for p in folder.iterdir():
        try:
            st = p.stat()
        except OSError:
            continue
        if p.name.startswith(".") and p.name.endswith(".tmp"):
            if now - st.st_mtime > 3600:
                with contextlib.suppress(OSError):
                    p.unlink()
            continue
        if p.suffix == ".pkl":
            entries.append((st.st_mtime, st.st_size, p))
    total = sum(size for _, size, _ in entries)
    for _, size, p in sorted(entries):
        if total <= max_bytes:
            break
        with contextlib.suppress(OSError):
            p.unlink()
            total -= size


def clear(folder: Path | None = None) -> int:
    """Remove every entry (tests, and a user who wants the space back); the count removed."""
    folder = folder or cache_dir()
    if folder is None or not folder.is_dir():
        return 0
    n = 0
    for p in folder.glob("*.pkl"):
        with contextlib.suppress(OSError):
            p.unlink()
            n += 1
    return n
