"""The command line's own bad inputs, refused before any work (README "Exit codes").

Each case is refused by name: exit 2, exactly one `error:` line on stderr naming the
option with its dashes, no traceback, and no output folder. The cases: work that
grows with one number (`--workers`, the atlas's `--resolution`, `--directions`,
`--stiffness-errors`), output paths longer than the file system allows, a `--port`
that is taken, a `--scheduler` where no Dask scheduler answers, and options a command
would silently ignore. The command line runs in-process (`cli.main(argv)`), except
where a real process is the point.
"""

import http.server
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from bfc_drake import cli
from bfc_drake.batch import atlas, limits, runner

ROOT = Path(__file__).resolve().parents[1]
STAND = str(ROOT / "scenarios" / "stand_two_feet.yaml")
BFC = str(ROOT / "scenarios" / "a_two_feet_push.yaml")
NAME_MAX = os.pathconf("/tmp", "PC_NAME_MAX")
PATH_MAX = os.pathconf("/tmp", "PC_PATH_MAX")


def run_cli(capsys, *argv) -> tuple[int, list[str]]:
    code = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, [line for line in err.splitlines() if line.strip()]


def assert_refused(code, lines, field, *fragments):
    assert code == 2, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith("error: ") and f"field '{field}'" in lines[0], lines[0]
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    assert "Traceback" not in lines[0] and "<command line>" not in lines[0], lines[0]


def folder_contents(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --------------------------------------------------------------------------- work bounds

def test_workers_bound_by_cores_and_memory(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bound, why = limits.max_local_workers()
    assert 1 <= bound <= limits.MAX_WORKERS
    for n in (bound + 1, 1000, limits.MAX_WORKERS):
        code, lines = run_cli(capsys, "batch", STAND, "--workers", n, "--out", tmp_path / "b")
        assert_refused(code, lines, "--workers", f"at most {bound} on this machine", f"got {n}",
                       "core(s)", f"{limits.WORKER_MEMORY_BYTES // 2**20} MiB")
    # The memory bound: 1.2 GiB available holds two workers of 500 MiB.
    monkeypatch.setattr(limits, "memory_available", lambda: int(1.2 * 2**30))
    assert limits.max_local_workers()[0] == min(2, limits.WORKERS_PER_CORE * runner.available_cores())
    code, lines = run_cli(capsys, "reproduce", "--quick", "--workers", 3, "--out", tmp_path / "r")
    assert_refused(code, lines, "--workers", "1.2 GiB of memory available", "room for 2", "got 3")
    assert limits.default_workers() <= 2
    monkeypatch.setattr(limits, "memory_available", lambda: 100 * 2**20)  # not even one worker's
    assert limits.default_workers() == 1  # the default still runs (one worker)
    assert folder_contents(tmp_path) == []


@pytest.mark.parametrize("argv, field, fragment", [
    (["batch", STAND, "--workers", "0"], "--workers", "must lie in 1-1024"),
    (["batch", STAND, "--workers", "-3"], "--workers", "must lie in 1-1024"),
    (["batch", STAND, "--workers", "1025"], "--workers", "must lie in 1-1024"),
    (["atlas", "--workers", str(10**9)], "--workers", "must lie in 1-1024"),
    (["bench", STAND, "--batch", "2", "--workers", "100000"], "--workers", "must lie in 1-1024"),
    (["batch", STAND, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers",
     "with --scheduler the workers are that cluster's own"),
], ids=["zero", "negative", "above_1024", "atlas_huge", "bench_batch", "with_scheduler"])
def test_workers_out_of_range(tmp_path, capsys, monkeypatch, argv, field, fragment):
    monkeypatch.chdir(tmp_path)
    code, lines = run_cli(capsys, *argv, "--out" if argv[0] != "bench" else "--duration",
                          tmp_path / "o" if argv[0] != "bench" else "0.1")
    assert_refused(code, lines, field, fragment)
    assert folder_contents(tmp_path) == []


@pytest.mark.parametrize("max_push, resolution", [
    (500.0, 500.0 / 2**20), (500.0, 1.0), (1e5, 1e5 / 2**20), (1.0, 0.5),
])
def test_bisection_steps_bound_accepted(max_push, resolution):
    steps = limits.bisection_steps(max_push, resolution)
    assert steps <= limits.MAX_BISECTION_STEPS
    assert steps == atlas.PushBisection(max_push, resolution).max_probes()


@pytest.mark.parametrize("argv, field, fragments", [
    (["--resolution", "1e-300"], "--resolution", ["1006 bisection steps", "at most 20"]),
    (["--resolution", "5e-324"], "--resolution", ["bisection steps", "at most 20"]),  # 500/5e-324 = inf
    (["--resolution", "1e-4"], "--resolution", ["23 bisection steps"]),  # 500 N / 1e-4 N: 2^22.3
    (["--max-push", "1e5", "--resolution", "0.09"], "--resolution", ["21 bisection steps"]),
    (["--resolution", "0"], "--resolution", ["must be greater than 0"]),
    (["--resolution", "-5"], "--resolution", ["must be greater than 0"]),
    (["--resolution", "nan"], "--resolution", ["must be finite"]),
    (["--resolution", "inf"], "--resolution", ["must be finite"]),
    (["--directions", "360", "--stiffness-errors", "0.1", "0.2", "0.3", "0.4", "--resolution", "0.1"],
     "--directions, --stiffness-errors, --resolution", ["plans", "at most 10000 per command"]),
    (["--directions", "0"], "--directions", ["at least 1"]),
    (["--directions", "361"], "--directions", ["at most 360"]),
    (["--stiffness-errors", *[str(0.001 * i) for i in range(101)]], "--stiffness-errors",
     ["at most 100 levels"]),
    (["--stiffness-errors", "0.2", "0.3", "0.2"], "--stiffness-errors", ["given twice: 0.2"]),
    (["--stiffness-errors", "0.0", "-0.0"], "--stiffness-errors", ["given twice"]),
    (["--stiffness-errors", "1"], "--stiffness-errors", ["(-1, 1)"]),
    (["--stiffness-errors", "nan"], "--stiffness-errors", ["(-1, 1)"]),
    (["--max-push", "5", "--resolution", "10"], "--max-push", ["below --resolution"]),
    (["--max-push", "1e6"], "--max-push", ["at most 100000"]),
    (["--max-push", "0"], "--max-push", ["greater than 0"]),
    (["--set", "pushes=[]"], "pushes", ["it has none"]),
    (["--set", "pushes[0].force=[0, 0, 100]"], "--set pushes[0].force", ["sets every push's force"]),
], ids=lambda v: "_".join(v) if isinstance(v, list) else None)
def test_atlas_work_bounds(tmp_path, capsys, monkeypatch, argv, field, fragments):
    monkeypatch.chdir(tmp_path)
    code, lines = run_cli(capsys, "atlas", BFC, *argv, "--out", tmp_path / "atlas")
    assert_refused(code, lines, field, *fragments)
    assert folder_contents(tmp_path) == []


def test_vertical_pushes_need_a_max_push(tmp_path, capsys):
    code, lines = run_cli(capsys, "atlas", BFC, "--set", "pushes[0]={body: torso, start: 0.5, "
                          "duration: 0.1, force: [0, 0, 50]}", "--out", tmp_path / "a")
    assert code == 2 and len(lines) == 1, lines
    assert "--set pushes[0].force" not in lines[0]  # a whole push is the user's to set
    assert "field 'pushes': every push is vertical or zero; give --max-push" in lines[0]


def test_batch_scenarios_bounded(tmp_path, capsys):
    code, lines = run_cli(capsys, "batch", *[STAND] * (limits.MAX_PLANNED_RUNS + 1), "--out", tmp_path / "b")
    assert_refused(code, lines, "SCENARIO", f"plans {limits.MAX_PLANNED_RUNS + 1} runs")
    assert folder_contents(tmp_path) == []


def test_plan_line():
    line = limits.plan_line("bfc-drake atlas", [5.0] * 48, 2, at_most=True)
    assert line == "bfc-drake atlas: up to 48 run(s), 240 s simulated on 2 worker(s)"


# --------------------------------------------------------------------------- atlas probe folders

def test_every_probe_gets_its_own_folder_and_name():
    """Magnitudes a `{:g}` name merged (six significant digits) each get their own folder."""
    out = Path("/o")
    b = atlas.PushBisection(1000.001, 0.001)  # 1000001 grid points: 20 bisection steps
    magnitudes = [b.lo + k * b.resolution for k in range(199_990, 200_010)]
    magnitudes += [100.0, 100.0 + 1e-13, 100.00000001, 1e-5, 1e-5 * (1 + 1e-15), 250.0]
    cells = [("bfc", e, a) for e in (0.2, 0.2000001, -0.2, 0.0, 1e-5) for a in (0.0, 51.42857142857143,
                                                                                   51.428571428571)]
    folders, names = set(), set()
    for c, e, a in cells:
        for m in magnitudes:
            folders.add(atlas.probe_dir(out, c, e, a, m))
            names.add(atlas.probe_name("a_two_feet_push" * 6, e, a, m))
    assert len(folders) == len(cells) * len(set(magnitudes))
    assert len(names) == len(folders)
    from bfc_drake.config.validation import NAME_PATTERN

    for name in names:
        assert NAME_PATTERN.fullmatch(name) and ".." not in name and len(name) <= 100, name
    for m in magnitudes:  # the folder name reads back as the magnitude, exactly
        assert float(atlas.probe_dir(out, "bfc", 0.2, 0.0, m).name[:-1]) == m
    assert atlas.probe_dir(out, "bfc", 0.2, 90.0, 250.0) == out / "runs/bfc/e0.2/d90/250N"


# --------------------------------------------------------------------------- output paths

LONG = "x" * (NAME_MAX + 45)


def _deep(tmp_path: Path, total: int) -> Path:
    """A path under tmp_path of about `total` bytes, in names of 200."""
    p = tmp_path
    while len(str(p)) < total - 201:
        p = p / ("y" * 200)
    return p / ("z" * max(1, total - len(str(p)) - 1))


@pytest.mark.parametrize("command", [
    ["run", STAND], ["compare", BFC], ["tune", STAND], ["batch", STAND, STAND], ["batch", STAND, "--bench"],
    ["reproduce", "--quick"], ["atlas", BFC],
], ids=lambda c: "_".join(Path(x).stem if "/" in x else x for x in c))
@pytest.mark.parametrize("where", ["long_name", "long_path", "long_with_run_files", "long_name_above"])
def test_out_path_lengths(tmp_path, capsys, monkeypatch, command, where):
    monkeypatch.chdir(tmp_path)
    if where == "long_name":
        out, fragment = tmp_path / LONG, f"is {len(LONG)} bytes long; this file system allows {NAME_MAX}"
    elif where == "long_name_above":
        out, fragment = tmp_path / LONG / "run", f"is {len(LONG)} bytes long"
    elif where == "long_path":
        out, fragment = _deep(tmp_path, PATH_MAX + 100), f"at most {PATH_MAX - 1} here"
    else:  # fits, but not with what the command writes into it
        out, fragment = _deep(tmp_path, PATH_MAX - 12), "which it creates"
    code, lines = run_cli(capsys, *command, "--out", out)
    assert_refused(code, lines, "--out", fragment)
    assert folder_contents(tmp_path) == []


@pytest.mark.parametrize("json_path", [
    lambda t: t / (LONG + ".json"), lambda t: t / LONG / "bench.json", lambda t: _deep(t, PATH_MAX + 5),
], ids=["long_name", "long_folder", "long_path"])
def test_bench_json_path_lengths(tmp_path, capsys, monkeypatch, json_path):
    monkeypatch.chdir(tmp_path)
    for batch in ([], ["--batch", "2"]):
        code, lines = run_cli(capsys, "bench", STAND, "--duration", "0.1", *batch, "--json",
                              json_path(tmp_path))
        assert_refused(code, lines, "--json", "bytes long")
    assert folder_contents(tmp_path) == []


def test_long_scenario_argument_is_not_found(tmp_path, capsys):
    code, lines = run_cli(capsys, "run", LONG, "--out", tmp_path / "o")
    assert code == 2 and len(lines) == 1 and "Traceback" not in lines[0], lines
    assert folder_contents(tmp_path) == []


# --------------------------------------------------------------------------- --port, --scheduler

def test_live_port_in_use_is_refused_without_a_folder(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "bfc_drake.cli", "run", "--live", "--port", str(port),
                            "--no-record", "--set", "duration=0.05", "--out", str(tmp_path / "live")],
                           cwd=tmp_path, capture_output=True, text=True, timeout=300)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert_refused(r.returncode, lines, "--port", f"port {port} on localhost is in use")
    assert folder_contents(tmp_path) == []


def test_meshcat_failing_to_bind_writes_nothing(tmp_path):
    """The port taken after the command line's check: simulate.run raises before any file."""
    from bfc_drake.config.loading import load_scenario
    from bfc_drake.loop import simulate

    scenario = load_scenario(STAND, ["duration=0.05"])
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(simulate.MeshcatPortError) as e:
            simulate.run(scenario, tmp_path / "out", record=False, progress=False, live=True, port=port)
    assert e.value.port == port
    assert folder_contents(tmp_path) == []


@pytest.mark.parametrize("argv, field, fragment", [
    (["run", STAND, "--port", "80"], "--port", "applies with --live only"),
    (["run", STAND, "--live", "--port", "70000"], "--port", "at most 65535"),
    (["run", STAND, "--live", "--port", "-1"], "--port", "at least 0"),
    (["run", STAND, "--no-record", "--camera", "side"], "--camera", "records nothing (--no-record"),
    (["run", STAND, "--set", "record=false", "--camera", "front"], "--camera", "record: false"),
    (["run", STAND, "--no-record", "--set", "record=true"], "--set record", "--no-record"),
    (["compare", BFC, "--no-record", "--set", "record=false"], "--set record", "--no-record"),
    (["batch", STAND, "--no-record", "--set", " record = true"], "--set record", "--no-record"),
    (["reproduce", "--no-record", "--set", "record=true"], "--set record", "--no-record"),
])
def test_run_options_that_would_be_ignored(tmp_path, capsys, monkeypatch, argv, field, fragment):
    monkeypatch.chdir(tmp_path)
    code, lines = run_cli(capsys, *argv, "--out", tmp_path / "o")
    assert_refused(code, lines, field, fragment)
    assert folder_contents(tmp_path) == []


class _Silent(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass


def test_probe_scheduler_tells_a_dask_scheduler_from_other_servers():
    """In-process: a server that greets at once, one that closes, one that stays silent."""
    def serve(greeting: bytes | None):
        srv = socket.socket()
        srv.bind(("127.0.0.1", 0))
        srv.listen()

        def accept():
            conn, _ = srv.accept()
            if greeting is not None:
                conn.sendall(greeting)
                time.sleep(0.3)
            conn.close()
            srv.close()

        threading.Thread(target=accept, daemon=True).start()
        return f"tcp://127.0.0.1:{srv.getsockname()[1]}"

    for greeting, fragment in ((b"SSH-2.0-OpenSSH_9.6\r\n", "it sent b'SSH-2.0-'"),
                               (b"HTTP/1.0 400 Bad request\r\n\r\n", "it sent b'HTTP/1.0'"),
                               (b"\x00" * 8, "not a Dask handshake"), (b"\xff" * 8, "not a Dask handshake"),
                               (b"", "sent no Dask handshake")):
        with pytest.raises(runner.BatchSetupError, match=re.escape(fragment)):
            runner.probe_scheduler(serve(greeting), timeout=2.0)
    t0 = time.monotonic()
    with pytest.raises(runner.BatchSetupError, match="cannot connect"):
        runner.probe_scheduler(f"tcp://127.0.0.1:{free_port()}", timeout=1.0)
    assert time.monotonic() - t0 < 3.0


def test_http_server_as_scheduler_exits_2_within_the_timeout(tmp_path):
    port = free_port()
    server = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"],
                              cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:  # the server is up when it accepts
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.1)
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "bfc_drake.cli", "batch", STAND, "--no-record",
                            "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "2",
                            "--out", str(tmp_path / "out")],
                           cwd=tmp_path, capture_output=True, text=True, timeout=120)
        elapsed = time.monotonic() - t0
    finally:
        server.terminate()
        server.wait(timeout=30)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert_refused(r.returncode, lines, "--scheduler", "is not a Dask scheduler",
                   "sent no Dask handshake within 2 s")
    assert elapsed < 2 + 10, elapsed  # the probe's 2 s and the imports
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["batch", "reproduce", "atlas"])
@pytest.mark.parametrize("argv, fragment", [
    (["--connect-timeout", "5"], "applies with --scheduler only"),
    (["--scheduler", "tcp://127.0.0.1:8786", "--connect-timeout", "0"], "must be greater than 0"),
    (["--scheduler", "tcp://127.0.0.1:8786", "--connect-timeout", "-1"], "must be greater than 0"),
    (["--scheduler", "tcp://127.0.0.1:8786", "--connect-timeout", "nan"], "must be finite"),
    (["--scheduler", "tcp://127.0.0.1:8786", "--connect-timeout", "1e9"], "must be at most 3600"),
], ids=["without_scheduler", "zero", "negative", "nan", "huge"])
def test_connect_timeout_refused(tmp_path, capsys, monkeypatch, command, argv, fragment):
    """--connect-timeout: seconds (> 0, at most an hour) to reach a --scheduler; refused
    before any connection is tried, and without --scheduler, which it would not apply to."""
    monkeypatch.chdir(tmp_path)
    scenario = {"batch": [STAND], "reproduce": ["--quick"], "atlas": [BFC]}[command]
    code, lines = run_cli(capsys, command, *scenario, *argv, "--out", tmp_path / "out")
    assert_refused(code, lines, "--connect-timeout", fragment)
    assert folder_contents(tmp_path) == []


# --------------------------------------------------------------------------- ignored combinations

@pytest.mark.parametrize("argv, field, fragment", [
    (["--batch", "2", "--compare-layout", "--json", "{tmp}/b.json"], "--compare-layout", "--batch times"),
    (["--batch", "2", "--repeats", "3"], "--repeats", "--batch times whole runs"),
    (["--batch", "2", "--plant-steps", "30"], "--plant-steps", "--batch times whole runs"),
    (["--batch", "2", "--all"], "--batch", "not --all"),
    (["--compare-layout", "--no-breakdown"], "--compare-layout", "--no-breakdown leaves out"),
    (["--repeats", "5", "--no-breakdown"], "--repeats", "--no-breakdown leaves out"),
    (["--plant-steps", "5", "--no-breakdown"], "--plant-steps", "--no-breakdown leaves out"),
    (["--workers", "2"], "--workers", "applies with --batch only"),
    (["--scheduler", "tcp://127.0.0.1:8786"], "--scheduler", "applies with --batch only"),
    (["--timeout", "5"], "--timeout", "applies with --batch only"),
    (["--connect-timeout", "5"], "--connect-timeout", "applies with --batch only"),
    (["--set", "duration=1"], "--set duration", "give that instead"),
    (["--batch", "2", "--set", "duration=1"], "--set duration", "give that instead"),
    (["--set", "record=true"], "--set record", "records nothing"),
    (["--duration", "4000"], "--duration", "at most 3600"),
    (["--batch", "2", "--duration", "4000"], "--duration", "at most 3600"),
    (["--duration", "1e-9"], "--duration", "at least one time_step"),
    (["--batch", "2", "--controllers", "bfc,mpc"], "--controllers", "--batch times one SCENARIO"),
    (["--controllers", "bfc,nope"], "--controllers", "expected distinct names"),
    (["--controllers", "bfc,bfc"], "--controllers", "expected distinct names"),
    (["--controllers", "bfc,mpc"], "stabilizer", "this one is !HoldConfig"),
])
def test_bench_combinations(tmp_path, capsys, monkeypatch, argv, field, fragment):
    monkeypatch.chdir(tmp_path)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    if "--duration" not in argv:
        argv += ["--duration", "0.1"]
    code, lines = run_cli(capsys, "bench", STAND, *argv)
    assert_refused(code, lines, field, fragment)
    assert folder_contents(tmp_path) == []


@pytest.mark.parametrize("argv, field, fragment", [
    (["--duration", "4000"], "--duration", "must be at most 3600 s"),
    (["--duration", "1e-9"], "--duration", "at least one time_step"),
    (["--duration", "0"], "--duration", "greater than 0"),
    (["--duration", "1", "--set", "duration=2"], "--set duration", "give one of them"),
    (["--stiffness-errors", "0.2", "--set", "model_error.stiffness=0.5"], "--set model_error.stiffness",
     "give one of them"),
    (["--set", "record=true"], "--set record", "record nothing"),
    (["--set", "pushes[0].force[1]=3"], "--set pushes[0].force[1]", "sets every push's force"),
])
def test_atlas_options_named_with_dashes(tmp_path, capsys, monkeypatch, argv, field, fragment):
    monkeypatch.chdir(tmp_path)
    code, lines = run_cli(capsys, "atlas", BFC, *argv, "--out", tmp_path / "atlas")
    assert_refused(code, lines, field, fragment)
    assert "field 'duration'" not in lines[0] and "field 'model_error.stiffness'" not in lines[0]
    assert folder_contents(tmp_path) == []


@pytest.mark.parametrize("content, fragment", [
    (None, "file not found"),
    ("folder", "is a folder, not an atlas.json"),
    ("not json {", "not an atlas.json of bfc-drake atlas (not JSON"),
    ('{"batch_bench": {"runs": 1}}', "not an atlas.json of bfc-drake atlas (no scenario, controllers"),
    ('[1, 2]', "not an atlas.json of bfc-drake atlas (no scenario"),
    ('{"scenario": "a", "controllers": [], "stiffness_errors": [], "directions_deg": [], "max_push_n": 1, '
     '"cells": [{"controller": "bfc"}]}', "(no cells[0].stiffness_error)"),
], ids=["missing", "folder", "not_json", "other_json", "a_list", "bad_cell"])
def test_atlas_render_refuses_what_is_not_an_atlas(tmp_path, capsys, monkeypatch, content, fragment):
    """`atlas --render FILE`: exit 2, one line naming the file, nothing written."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "in" / "atlas.json"
    if content == "folder":
        path.mkdir(parents=True)
    elif content is not None:
        path.parent.mkdir()
        path.write_text(content)
    before = folder_contents(tmp_path)
    code, lines = run_cli(capsys, "atlas", "--render", path, "--out", tmp_path / "out")
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"error: {path}: ") and fragment in lines[0], lines[0]
    assert folder_contents(tmp_path) == before


@pytest.mark.parametrize("argv, named", [
    ([BFC], "SCENARIO"), (["--directions", "8"], "--directions"), (["--set", "duration=1"], "--set"),
    (["--workers", "1", "--criterion", "stood"], "--criterion, --workers"), (["--resume"], "--resume"),
    (["--connect-timeout", "3"], "--connect-timeout"),
], ids=["scenario", "directions", "set", "workers_criterion", "resume", "connect_timeout"])
def test_atlas_render_refuses_the_options_of_a_run(tmp_path, capsys, monkeypatch, argv, named):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "atlas.json"
    path.write_text("{}")
    code, lines = run_cli(capsys, "atlas", "--render", path, *argv)
    assert_refused(code, lines, "--render", f"{named} would be ignored")
    assert folder_contents(tmp_path) == ["atlas.json"]


@pytest.mark.parametrize("argv, field", [
    (["--set", "baseline.k_p=3"], "--set baseline.k_p"),
    (["--set", "baseline.A_cop[0]=0.2"], "--set baseline.A_cop[0]"),
    (["--set", "baseline.omega_z=4"], "--set baseline.omega_z"),
    (["--set", "baseline.gains_mode=explicit"], "--set baseline.gains_mode"),
    (["--set", "stabilizer.q_com=[1, 1, 1, 1]"], "--set stabilizer.q_com"),
    (["--set", "record=true"], "--set record"),
])
def test_tune_set_of_what_the_grid_sets(tmp_path, capsys, monkeypatch, argv, field):
    monkeypatch.chdir(tmp_path)
    code, lines = run_cli(capsys, "tune", BFC, *argv, "--out", tmp_path / "tune")
    assert_refused(code, lines, field)
    assert folder_contents(tmp_path) == []
