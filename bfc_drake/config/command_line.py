"""Command-line checks made before any work (`bfc_drake.cli`, the batch commands): bad input, exit 2.

- `check_cli_number`: an option's number, finite and within its range.
- `check_out_dir`, `check_out_file`: an output folder or file that can be written.

- `check_path_lengths`: an output path, and everything a command will create under
  it, within the file system's limits on a name (`PC_NAME_MAX`) and a path
  (`PC_PATH_MAX`); the operating system would refuse them mid-run.
- `check_port_free`: `run --live --port P` with P free on localhost.
- `refuse_set`: a `--set` of a field the command sets itself (it would be ignored).
- `check_bench_options`, `check_json`: bench's option combinations and its report file.
- `check_motion_fits`, `validate_with_duration`: a scenario whose duration an option gives
  (`bench --duration`, the atlas's `--duration`), its failures named by the option.
"""

import errno
import math
import os
import re
import socket
from pathlib import Path

from bfc_drake.config.errors import ScenarioError

# The longest names a run writes into its folder (`simulate.OWNED_FILES`, `plots/`, the
# temporary file metrics.json is written through, with the largest Linux pid).
RUN_FOLDER_ENTRIES = ("plots/com_error_x.png", ".metrics.json.4194304.tmp", "recording.html")
# The probe file `validation.check_out_dir` writes to prove a folder writable.
WRITE_PROBE = ".bfc_write_probe_4194304"
NAME_MAX_DEFAULT, PATH_MAX_DEFAULT = 255, 4096  # Linux's, when the system does not say


def _shown(text: str, n: int = 32) -> str:
    return repr(text if len(text) <= n else text[:n] + "...")


def _limits(path: Path) -> tuple[int, int]:
    """(PC_NAME_MAX, PC_PATH_MAX) of the file system `path` is, or would be, on: asked of
    its nearest existing folder."""
    folder = None
    for p in (path, *path.parents):
        try:
            if p.is_dir():
                folder = p
                break
        except OSError:  # a name too long to look up
            continue
    limits = []
    for name, default in (("PC_NAME_MAX", NAME_MAX_DEFAULT), ("PC_PATH_MAX", PATH_MAX_DEFAULT)):
        try:
            value = os.pathconf(folder, name) if folder is not None else -1
        except (OSError, ValueError):
            value = -1
        limits.append(value if value and value > 0 else default)
    return limits[0], limits[1]


def check_path_lengths(label: str, option: str, path, below=(), is_file: bool = False) -> None:
    """Refuse `path` (`option`'s) when a name in it, or in `path / b` for each relative
    path `b` the command will create, is longer than the file system allows, or when
    one of those paths is. Lengths are in bytes of the file system's encoding; paths
    are checked absolute (the batch's workers get them so)."""
    path = Path(os.path.abspath(os.fsdecode(path)))
    name_max, path_max = _limits(path)
    own = [] if is_file else [WRITE_PROBE]
    for rel in ("", *own, *below):
        full = path / rel if rel else path
        what = "" if not rel else f" (with {rel}, which it creates)"
        for part in full.parts[1:]:
            size = len(os.fsencode(part))
            if size > name_max:
                raise ScenarioError(
                    f"{label}: field '{option}': the name {_shown(part)}{what} is {size} bytes long; "
                    f"this file system allows {name_max}")
        size = len(os.fsencode(str(full)))
        if size >= path_max:
            raise ScenarioError(
                f"{label}: field '{option}': the path {_shown(str(full))}{what} is {size} bytes long; "
                f"at most {path_max - 1} here")


def check_port_free(label: str, port: int) -> None:
    """`--port`: Meshcat serves on localhost; refuse a port something already listens on
    (or that this user may not bind). 0 (any free port) is always free."""
    if not port:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # a closed socket's TIME_WAIT is no owner
        try:
            s.bind(("127.0.0.1", port))
        except OSError as e:
            why = ("in use" if e.errno == errno.EADDRINUSE else
                   "not allowed to this user" if e.errno == errno.EACCES else e.strerror or str(e))
            raise ScenarioError(f"{label}: field '--port': port {port} on localhost is {why}; give "
                                f"another, or --port 0 for any free one") from None


def set_keys(overrides) -> list[str]:
    """The field paths of `--set KEY.PATH=VALUE` overrides, spaces removed."""
    return ["".join(o.split("=", 1)[0].split()) for o in overrides]


def refuse_set(label: str, overrides, pattern: str, why: str) -> None:
    """Refuse a `--set` of the field `pattern` (a field path, `[*]` for any index) or of
    anything inside it: a field the command sets itself, so the `--set` would be ignored."""
    regex = re.compile(re.escape(pattern).replace(r"\[\*\]", r"\[\d+\]") + r"(\[\d+\]|\..*)?")
    for key in set_keys(overrides):
        if regex.fullmatch(key):
            raise ScenarioError(f"{label}: field '--set {key}': {why}")


def check_bench_options(args) -> None:
    """The combinations of bench's options it would not honour, refused by name."""
    label = "bfc-drake bench"

    def refuse(option, why):
        raise ScenarioError(f"{label}: field '{option}': {why}")

    attribution = (("--compare-layout", args.compare_layout), ("--repeats", args.repeats is not None),
                   ("--plant-steps", args.plant_steps is not None))
    if args.batch is not None:
        if args.all:
            refuse("--batch", "times one SCENARIO, not --all")
        for option, given in attribution:
            if given:
                refuse(option, "times plant steps within one instrumented run; --batch times whole runs "
                               "(the batch speed-up), uninstrumented")
    else:
        for option, value in (("--workers", args.workers), ("--scheduler", args.scheduler),
                              ("--timeout", args.timeout), ("--connect-timeout", args.connect_timeout)):
            if value is not None:
                refuse(option, "applies with --batch only (bench alone times one run in this process)")
        if not args.breakdown:
            for option, given in attribution:
                if given:
                    refuse(option, "is part of the attribution, which --no-breakdown leaves out")
    refuse_set(label, args.set, "duration", "bench simulates --duration; give that instead")
    refuse_set(label, args.set, "record", "bench records nothing")


def check_json(args, default: str | None):
    """--json (or `default`): a file that can be written, its name and path within the
    file system's limits; the default's folder is created. None without either."""

    if args.json is None and default is None:
        return None
    json_path = Path(default if args.json is None else args.json)
    check_path_lengths(args.label, "--json", json_path, is_file=True)
    if args.json is None and not json_path.parent.exists():
        try:
            json_path.parent.mkdir(parents=True)
        except OSError as e:
            raise ScenarioError(f"{args.label}: field '--json': cannot create its folder {json_path.parent}: "
                                f"{e.strerror}") from None
    check_out_file(json_path, args.label, "--json")
    return json_path


def check_cli_number(label: str, option: str, value, minimum=None, integer=False,
                     maximum=None) -> None:
    """A command-line number: finite, > `minimum` (float) or >= `minimum` (integer),
    and <= `maximum`."""
    def bad(what):
        raise ScenarioError(f"{label}: field '{option}': {what}, got {value!r}")

    if maximum is not None and value > maximum:
        bad(f"must be at most {maximum:g}")
    if integer:
        if minimum is not None and value < minimum:
            bad(f"must be at least {minimum}")
        return
    if not math.isfinite(value):
        bad("must be finite")
    if minimum is not None and value <= minimum:
        bad(f"must be greater than {minimum:g}")


def check_out_dir(out: Path, label: str) -> None:
    """Refuse an output folder that cannot be one, before any work: a file, under a file,
    or not writable. Creates the folder (a probe write proves it writable)."""
    def bad(what):
        raise ScenarioError(f"{label}: field '--out': {what}: {out}")

    out = Path(out)
    if out.exists() and not out.is_dir():
        bad("is a file, not a folder")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                bad(f"lies under the file {parent}")
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".bfc_write_probe_{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        bad(f"not writable ({e.strerror or e})")


def check_out_file(path: Path, label: str, option: str) -> None:
    """Refuse an output file that cannot be written, before any work: a folder, under
    a file, or in a folder that is missing or not writable. Writes nothing."""
    def bad(what):
        raise ScenarioError(f"{label}: field '{option}': {what}: {path}")

    path = Path(path)
    if path.is_dir():
        bad("is a folder, not a file")
    parent = path.parent if str(path.parent) else Path(".")
    for p in (parent, *parent.parents):
        if p.exists():
            if not p.is_dir():
                bad(f"lies under the file {p}")
            break
    if not parent.is_dir():
        bad(f"its folder {parent} does not exist")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        bad("not writable")


def check_motion_fits(scenario, duration: float, label: str, option: str = "--duration") -> None:
    """Refuse a run duration, given by `option`, that ends before the (checked) scenario's
    motion does: the option cut it short, not the file's `motion:` block."""
    from bfc_drake.config.motion import motion_end  # noqa: PLC0415 - only with a motion

    if scenario.motion is None:
        return
    end, what = motion_end(scenario.motion, [c.name for c in scenario.contacts])
    if end > duration + 1e-9:
        raise ScenarioError(f"{label}: field '{option}': {duration:g} s ends before the scenario's motion "
                            f"({what} at {end:g} s)")


def validate_with_duration(scenario, label: str, option: str = "--duration") -> None:
    """Check `scenario`, whose `duration` the option `option` set: the motion it would cut
    short (`check_motion_fits`) and every field, with `duration`'s failures named `option`."""
    from bfc_drake.config.validation import validate  # noqa: PLC0415 - needs Drake

    check_motion_fits(scenario, scenario.duration, label, option)
    try:
        validate(scenario, label)
    except ScenarioError as e:
        raise ScenarioError(str(e).replace("field 'duration'", f"field '{option}'")) from None
