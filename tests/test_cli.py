"""`bfc-drake` end to end: exit codes, one-line errors, run folders (design.md "Run outputs")."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bfc_drake.cli.common import resolve_scenario_path, verdict
from bfc_drake.loop.metrics import LOG_DOC, LOG_DOC_MOTION

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = "scenarios/stand_two_feet.yaml"

METRIC_KEYS = {
    "scenario", "controller", "duration_s", "completed", "fell", "fall_time_s",
    "com_error_max_m", "com_error_final_m", "contacts", "wall_time_s", "realtime_factor", "events",
}
CONTACT_KEYS = {"cop_max_abs_m", "cop_margin_min_m", "friction_ratio_max", "lost_contact"}
RUN_FILES = ("scenario.yaml", "metrics.json", "log.npz", "recording.html")


def cli(*args, cwd=ROOT, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "bfc_drake.cli", *map(str, args)],
        cwd=cwd, capture_output=True, text=True, timeout=timeout,
    )


def _error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.strip()]


# (file name, file text, field named in the message)
BAD_INPUT = [
    ("unknown_field.yaml", "name: x\nfoo: 1\n", "foo"),
    ("unknown_nested.yaml", "initial:\n  comm: [0, 0, 0.78]\n", "initial.comm"),
    ("string_for_float.yaml", "duration: fast\n", "duration"),
    ("float_for_list.yaml", "initial:\n  com: 0.5\n", "initial.com"),
    ("negative_stiffness.yaml", "contacts:\n- {name: RF, stiffness: -3.0e4}\n",
     "contacts[0].stiffness"),
    ("unknown_contact.yaml", "contacts:\n- {name: XX}\n", "contacts[0].name"),
    ("not_finite.yaml", "duration: .inf\n", "duration"),
]


@pytest.mark.parametrize("name, text, field", BAD_INPUT, ids=[b[0] for b in BAD_INPUT])
def test_bad_file_exits_2_with_one_line(tmp_path, name, text, field):
    path = tmp_path / name
    path.write_text(text)
    r = cli("run", path, "--out", tmp_path / "out")
    assert r.returncode == 2, r.stderr
    lines = _error_lines(r.stderr)
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("error: ")
    assert name in lines[0] and f"'{field}'" in lines[0]
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists(), "bad input must not start a run"


def test_missing_file_exits_2(tmp_path):
    r = cli("run", tmp_path / "missing.yaml")
    assert r.returncode == 2
    lines = _error_lines(r.stderr)
    assert len(lines) == 1 and "missing.yaml" in lines[0] and "file not found" in lines[0]
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("override, field", [
    ("duration=fast", "duration"),
    ("contacts[0].stifness=1", "contacts[0].stifness"),
    ("contacts[9].stiffness=1", "contacts[9].stiffness"),
    ("duration=.nan", "duration"),
])
def test_bad_set_exits_2(tmp_path, override, field):
    r = cli("run", SCENARIO, "--set", override, "--out", tmp_path / "out")
    assert r.returncode == 2, r.stderr
    lines = _error_lines(r.stderr)
    assert len(lines) == 1, r.stderr
    assert "stand_two_feet.yaml" in lines[0] and f"'{field}'" in lines[0]
    assert "Traceback" not in r.stderr


def test_bench_bad_input_exits_2(tmp_path):
    r = cli("bench", tmp_path / "missing.yaml")
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_scenario_path_resolution(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    repository_file = (ROOT / SCENARIO).resolve()  # the package's (scenarios/ links to it)
    for arg in (None, SCENARIO, "stand_two_feet", "stand_two_feet.yaml"):  # not in cwd: the repository's
        found = resolve_scenario_path(arg)
        assert found.is_absolute() and found.resolve() == repository_file, (arg, found)
    assert resolve_scenario_path("nope.yaml") == Path("nope.yaml")
    (tmp_path / "scenarios").mkdir()
    (tmp_path / SCENARIO).write_text("name: local\n")
    assert resolve_scenario_path(SCENARIO) == Path(SCENARIO)  # the cwd's wins


def test_verdict_lines():
    stood = {"scenario": "s", "completed": True, "fell": False, "duration_s": 5.0,
             "com_error_max_m": 0.0012, "com_error_final_m": 0.0003, "wall_time_s": 14.1,
             "realtime_factor": 0.36,
             "contacts": {"RF": {"cop_margin_min_m": 0.065, "friction_ratio_max": 0.02,
                                 "lost_contact": False}}}
    assert verdict(stood, "runs/s") == (
        "s: STOOD 5.00 s, CoM error max 1.2 mm, final 0.3 mm, min CoP margin 65 mm, "
        "max friction ratio 0.02, wall 14.1 s (RTF 0.36) -> runs/s")
    fell = dict(stood, completed=False, fell=True, fall_time_s=1.56, fall_reason="CoM too low")
    assert verdict(fell, "o").startswith("s: FELL at 1.56 s (CoM too low), CoM error max")
    broken = {"scenario": "s", "completed": False, "error": "RuntimeError: boom\nmore"}
    assert verdict(broken, "o") == "s: ERROR (RuntimeError: boom more) -> o"


def _check_run_folder(out: Path) -> dict:
    for name in RUN_FILES:
        assert (out / name).is_file(), f"{name} missing in {out}"
    metrics = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics), METRIC_KEYS - set(metrics)
    assert metrics["contacts"], "no contacts in metrics.json"
    for name, c in metrics["contacts"].items():
        assert CONTACT_KEYS <= set(c), (name, CONTACT_KEYS - set(c))
        assert len(c["cop_max_abs_m"]) == 2
        assert isinstance(c["lost_contact"], bool)
    assert isinstance(metrics["events"], list)
    html = (out / "recording.html").read_text()
    assert "<html" in html.lower()
    remote = re.compile(r"<(script|link)\b[^>]*\b(src|href)\s*=\s*[\"']?(https?:)?//", re.I)
    assert not remote.search(html), "recording.html loads a remote script or stylesheet"
    with np.load(out / "log.npz") as log:
        assert set(LOG_DOC) <= set(log.files), set(LOG_DOC) - set(log.files)
    return metrics


@pytest.mark.slow
def test_run_writes_run_folder(tmp_path):
    out = tmp_path / "run"
    r = cli("run", SCENARIO, "--out", out, "--set", "duration=0.3")
    assert r.returncode == 0, r.stderr
    metrics = _check_run_folder(out)
    assert metrics["scenario"] == "stand_two_feet"
    assert metrics["completed"] is True and metrics["fell"] is False
    assert metrics["fall_time_s"] is None
    assert metrics["duration_s"] == pytest.approx(0.3)
    assert metrics["com_error_max_m"] < 0.02
    assert "duration: 0.3" in (out / "scenario.yaml").read_text()
    line = r.stdout.strip().splitlines()[-1]
    assert line.startswith("stand_two_feet: STOOD 0.30 s") and line.endswith(f"-> {out}")


@pytest.mark.slow
def test_forced_fall_still_writes_everything(tmp_path):
    out = tmp_path / "fall"
    r = cli("run", SCENARIO, "--out", out, "--set", "duration=0.3",
            "--set", "monitor.com_height_min=10")
    assert r.returncode == 0, r.stderr
    metrics = _check_run_folder(out)
    assert metrics["fell"] is True and metrics["completed"] is False
    assert metrics["fall_time_s"] is not None
    assert "FELL at" in r.stdout


@pytest.mark.slow
def test_fall_mid_run(tmp_path):
    """The CoM drifts by about 1 mm in 0.2 s: a 0.3 mm limit stops the run early."""
    out = tmp_path / "mid"
    r = cli("run", SCENARIO, "--out", out, "--no-record", "--set", "duration=0.5",
            "--set", "monitor.com_error_max=0.0003")
    assert r.returncode == 0, r.stderr
    assert not (out / "recording.html").exists()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fell"] is True
    assert 0.0 < metrics["fall_time_s"] < 0.5
    assert metrics["duration_s"] == pytest.approx(metrics["fall_time_s"], abs=2e-3)
    with np.load(out / "log.npz") as log:
        assert log["t"][-1] == pytest.approx(metrics["fall_time_s"], abs=2e-3)


@pytest.mark.slow
def test_internal_error_exits_1_after_writing(tmp_path):
    """A file where the run writes its plots/ folder: the run cannot write them (a contact
    out of reach, once the inverse kinematics' failure here, is now refused as bad input)."""
    out = tmp_path / "err"
    out.mkdir()
    (out / "plots").write_text("in the way")
    r = cli("run", SCENARIO, "--out", out, "--no-record", "--set", "duration=0.1")
    assert r.returncode == 1, r.stderr
    assert (out / "scenario.yaml").is_file() and (out / "log.npz").is_file()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is False and "writing plots" in metrics["error"]
    assert _error_lines(r.stderr)[-1].startswith("error: ")
    assert "ERROR" in r.stdout


@pytest.mark.slow
def test_default_scenario_from_any_directory(tmp_path):
    r = cli("run", "--no-record", "--set", "duration=0.05", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "runs" / "stand_two_feet" / "metrics.json").is_file()


@pytest.mark.slow
def test_bench(tmp_path):
    r = cli("bench", SCENARIO, "--duration", "0.1", "--plant-steps", "20", "--compare-layout",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout.strip().splitlines()[-1])["bench"]
    for key in ("build_time_s", "wall_time_s", "realtime_factor", "step_ms", "plant_step_ms",
                "controller_tick_ms"):
        assert report[key] > 0, key
    assert {"state_estimator", "ft_sensors", "stabilizer", "whole_body_qp", "passivity_torque",
            "logger", "fall_monitor"} <= set(report["system_ms"])
    assert isinstance(report["parts_add_up"], bool)
    assert [p.name for p in (tmp_path / "runs").iterdir()] == ["bench"], "bench writes no run folder"
    assert [p.name for p in tmp_path.iterdir()] == ["runs"], "nothing outside runs/"
    full = json.loads((tmp_path / "runs" / "bench" / "bench.json").read_text())
    assert full["realtime_factor"] == report["realtime_factor"]
    assert full["steps_timed"] == 100
    assert full["plant_step_samples"] == 20
    for part in ("controller_stack_ms", "plant_step_at_loop_states_ms", "framework_ms",
                 "measured_step_ms"):
        assert set(full[part]) == {"median", "p99", "mean"}, part
    from bfc_drake.config.schema import LAYOUTS
    assert set(full["layouts"]) == set(LAYOUTS)
    assert full["layouts"][full["contact_layout"]]["ratio_to_default"] == 1.0
    assert "| **measured step** |" in r.stdout and "| contact layout |" in r.stdout


@pytest.mark.slow
def test_bench_with_a_slower_controller(tmp_path):
    """control_period 2 ms: the hold is a system of the stack, the systems' figures are per
    tick (two plant steps), the parts add up by their means."""
    r = cli("bench", SCENARIO, "--duration", "0.1", "--plant-steps", "5", "--set", "control_period=0.002",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    full = json.loads((tmp_path / "runs" / "bench" / "bench.json").read_text())
    assert full["steps_per_tick"] == 2 and full["steps_timed"] == 100
    assert "control_hold" in full["systems_ms"]
    assert full["parts_statistic"] == "mean"
    assert "per tick of 2 steps" in r.stdout


def test_console_script_help():
    exe = shutil.which("bfc-drake", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.skip("bfc-drake console script not installed next to this interpreter")
    r = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "run" in r.stdout and "bench" in r.stdout


def test_docs_document_log_names_and_scenarios():
    """The guide's run outputs page names every log.npz series; the README's scenario table
    every scenario file."""
    outputs = (ROOT / "docs" / "run_outputs.md").read_text()
    missing = [name for name in (*LOG_DOC, *LOG_DOC_MOTION) if f"`{name}`" not in outputs]
    assert not missing, f"docs/run_outputs.md does not document log.npz names {missing}"
    readme = (ROOT / "README.md").read_text()
    for path in (ROOT / "scenarios").glob("*.yaml"):
        assert f"scenarios/{path.name}" in readme, f"README.md does not list {path.name}"
