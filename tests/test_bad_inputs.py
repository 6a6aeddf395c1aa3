"""The bad-input corpus (README, "Exit codes"), and truthful run folders, as tests.

Each bad input is refused by name: exit 2, exactly one `error:` line on stderr naming
the field (or, for a file that cannot be read as YAML, the place), no traceback, and
no output folder. The command line runs in-process (`cli.main(argv)`), except where
a real process is the point (signals, the pydrake import).
"""

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bfc_drake import cli
from bfc_drake.cli.common import verdict
from bfc_drake.loop import metrics

ROOT = Path(__file__).resolve().parents[1]
STAND = str(ROOT / "scenarios" / "stand_two_feet.yaml")
BFC = str(ROOT / "scenarios" / "a_two_feet_push.yaml")
TABLE = str(ROOT / "scenarios" / "b_four_table_push.yaml")

# Bad files: name -> bytes of the file
FILES = {
    "latin1.yaml": "name: caf\xe9\n".encode("latin-1"),
    "binary.yaml": b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR",
    "deep.yaml": b"name: " + b"[" * 5000 + b"]" * 5000 + b"\n",
    "invalid.yaml": b"name: x\nduration: [1, 2\n",
    "duplicate.yaml": b"name: x\nduration: 1\nduration: 2\n",
    "duplicate_nested.yaml": b"contacts:\n- {name: RF, support: floor, support: floor}\n",
    "empty.yaml": b"",
    "comment_only.yaml": b"# nothing here\n",
    # 9**7 values once expanded ("billion laughs")
    "alias_bomb.yaml": ("name: x\na: &a [1, 2, 3, 4, 5, 6, 7, 8, 9]\n" + "".join(
        f"{n}: &{n} [{', '.join([f'*{p}'] * 9)}]\n"
        for p, n in zip("abcdef", "bcdefg", strict=True))).encode(),
    "alias_cycle.yaml": b"name: &a [*a]\n",
    "control_char.yaml": b"name: x\nduration: 1\x07\n",
    "two_documents.yaml": b"name: a\n---\nname: b\n",
}

# (id, command, scenario (a FILES name or a path), extra arguments, text the error line
# must contain). The field is always given as it appears in the message.
CASES = [
    # -- stabilizer and baseline fields
    ("bfc_q_com_length", "run", BFC, ["--set", "stabilizer.q_com=[1, 2]"],
     "field 'stabilizer.q_com': expected 4 entries"),
    ("bfc_q_com_negative", "run", BFC, ["--set", "stabilizer.q_com[0]=-1e4"],
     "field 'stabilizer.q_com[0]': must be non-negative"),
    ("bfc_q_contact_zero", "run", BFC, ["--set", "stabilizer.q_contact[0]=0"],
     "field 'stabilizer.q_contact[0]': must be positive"),
    ("bfc_q_contact_orientation_zero", "run", BFC, ["--set", "stabilizer.q_contact[1]=0"],
     "field 'stabilizer.q_contact[1]': must be positive"),
    ("bfc_p_contact", "run", BFC, ["--set", "stabilizer.p_contact=-1"],
     "field 'stabilizer.p_contact': must be positive"),
    ("bfc_w_f_above_1", "run", BFC, ["--set", "stabilizer.w_f=[2, 2, 2]"],
     "field 'stabilizer.w_f[0]': must lie in [0, 1]"),
    ("bfc_w_f_negative", "run", BFC, ["--set", "stabilizer.w_f=[-1, 0, 0.5]"],
     "field 'stabilizer.w_f[0]': must lie in [0, 1]"),
    ("bfc_w_f_broadcast", "run", BFC, ["--set", "stabilizer.w_f=[0.5]"],
     "field 'stabilizer.w_f': expected 3 entries"),
    ("bfc_w_t_length", "run", BFC, ["--set", "stabilizer.w_t=[0, 0, 0, 0]"],
     "field 'stabilizer.w_t': expected 3 entries"),
    ("bfc_tangential_ratio", "run", BFC, ["--set", "stabilizer.tangential_stiffness_ratio=-1"],
     "field 'stabilizer.tangential_stiffness_ratio': must be positive"),
    ("bfc_tangential_ratio_tiny", "run", BFC, ["--set", "stabilizer.tangential_stiffness_ratio=1e-300"],
     "field 'stabilizer.tangential_stiffness_ratio': must lie in [1e-3, 1e3]"),
    ("baseline_gains_mode", "run", BFC, ["--set", "baseline.gains_mode=bogus"],
     "field 'baseline.gains_mode': unknown mode 'bogus'"),
    ("baseline_A_cop_length", "run", BFC, ["--set", "baseline.A_cop=[0.01]"],
     "field 'baseline.A_cop': expected 2 entries"),
    ("baseline_A_cop_zero", "run", BFC, ["--set", "baseline.A_cop=[0, 0.01]"],
     "field 'baseline.A_cop[0]': must be positive"),
    ("baseline_T_i", "run", BFC, ["--set", "baseline.T_i=0"], "field 'baseline.T_i': must be positive"),
    ("baseline_T_d", "run", BFC, ["--set", "baseline.T_d=0"], "field 'baseline.T_d': must be positive"),
    ("baseline_pole", "run", BFC, ["--set", "baseline.alpha=1"], "field 'baseline.alpha': must be negative"),
    ("baseline_vel_filter", "run", BFC, ["--set", "baseline.vel_filter_gain=1"],
     "field 'baseline.vel_filter_gain': must lie in [0, 1)"),
    ("feet_damping_k_p", "run", STAND, ["--set", "stabilizer=!FeetDampingConfig {k_p: -1}"],
     "field 'stabilizer.k_p': must be non-negative"),
    ("hold_kd", "run", STAND, ["--set", "stabilizer.kd=-1"], "field 'stabilizer.kd': must be non-negative"),
    ("qp_base_kp", "run", STAND, ["--set", "qp.base_kp=-1"], "field 'qp.base_kp': must be non-negative"),
    ("torque_leak", "run", STAND, ["--set", "torque.reference_leak=-1"],
     "field 'torque.reference_leak': must be non-negative"),
    ("infeasible_fallback", "run", STAND, ["--set", "internal_forces.infeasible_fallback=held"],
     "field 'internal_forces.infeasible_fallback': unknown fallback 'held'"),
    ("initial_com_below_floor", "run", STAND, ["--set", "initial.com[2]=-0.1"],
     "field 'initial.com[2]': must be above the floor"),
    ("base_bias_range", "run", STAND, ["--set", "estimation.base_rpy_bias_deg[1]=400"],
     "field 'estimation.base_rpy_bias_deg[1]': must lie in [-180, 180]"),
    ("time_step_too_small", "run", STAND, ["--set", "time_step=1e-6"],
     "field 'time_step': must be at least 1e-5 s"),
    # -- the environment against the supports; pushes
    ("foot_above_floor", "run", STAND, ["--set", "contacts[0].position=[0.02, -0.1, 0.5]"],
     "field 'contacts[0].position': +500.0 mm off the surface of support 'floor'"),
    ("foot_below_floor", "run", STAND, ["--set", "contacts[1].position=[0.02, 0.1, -0.01]"],
     "field 'contacts[1].position': -10.0 mm off the surface"),
    ("hand_off_table", "run", TABLE, ["--set", "contacts[2].position=[0.1, -0.25, 0.75]"],
     "field 'contacts[2].position': outside support 'table'"),
    ("hand_off_inclined_panel", "run", str(ROOT / "scenarios" / "c_four_noncoplanar_push.yaml"),
     ["--set", "contacts[3].position=[0.30, 0.45, 1.0]"],
     "field 'contacts[3].position': +35.4 mm off the surface of support 'panel'"),
    ("foot_off_floor_extent", "run", STAND, ["--set", "contacts[0].position=[5, 0, 0]"],
     "field 'contacts[0].position': outside support 'floor'"),
    ("foot_tilted", "run", STAND, ["--set", "contacts[0].rpy_deg=[10, 0, 0]"],
     "field 'contacts[0].rpy_deg': the contact normal is 10.0°"),
    ("push_unknown_body", "run", BFC, ["--set", "pushes[0].body=nose"],
     "field 'pushes[0].body': unknown body 'nose'; valid bodies: pelvis, torso"),
    # -- files and --set
    ("file_not_utf8", "run", "latin1.yaml", [], "latin1.yaml: not UTF-8 text (byte 0xe9 at line 1"),
    ("file_binary", "run", "binary.yaml", [], "binary.yaml: not a text file"),
    ("file_deep", "run", "deep.yaml", [], "deep.yaml: invalid YAML at line 1, column"),
    ("file_invalid_yaml", "run", "invalid.yaml", [], "invalid.yaml: invalid YAML at line 3, column 1"),
    ("file_duplicate_key", "run", "duplicate.yaml", [],
     "field 'duration': key given twice (line 3, column 1; first at line 2, column 1)"),
    ("file_duplicate_nested", "run", "duplicate_nested.yaml", [],
     "field 'contacts[0].support': key given twice"),
    ("file_empty", "run", "empty.yaml", [], "empty.yaml: the file is empty"),
    ("file_comment_only", "run", "comment_only.yaml", [], "comment_only.yaml: the file is empty"),
    ("file_alias_bomb", "run", "alias_bomb.yaml", [], "alias_bomb.yaml: invalid YAML: more than 100000"),
    ("file_alias_cycle", "run", "alias_cycle.yaml", [], "alias_cycle.yaml: invalid YAML: an alias"),
    ("file_control_char", "run", "control_char.yaml", [],
     "control_char.yaml: invalid YAML at line 2, column 12: character #x0007"),
    ("file_two_documents", "run", "two_documents.yaml", [],
     "two_documents.yaml: invalid YAML at line 2, column 1: but found another document"),
    ("file_is_a_folder", "run", str(ROOT / "scenarios"), [], "scenarios: is a folder"),
    ("set_tag_on_scalar", "run", STAND, ["--set", "duration=!Foo 1"],
     "field 'duration': cannot parse value '!Foo 1' at line 1, column 1"),
    ("duration_too_long", "run", STAND, ["--set", "duration=4000"],
     "field 'duration': must be at most 3600 s"),
    ("set_malformed_path", "run", STAND, ["--set", "contacts[0.stiffness=1e4"],
     "field 'contacts[0.stiffness': malformed override path"),
    ("set_trailing_dot", "run", STAND, ["--set", "initial.=1"], "field 'initial.': malformed override path"),
    ("set_duplicate_key", "run", BFC, ["--set", "stabilizer={p_contact: 1, p_contact: 2}"],
     "field 'stabilizer.p_contact': key given twice"),
    # -- names and output folders
    ("name_300_chars", "run", STAND, ["--set", "name=" + "a" * 300],
     "field 'name': must be a safe file name"),
    ("name_parent", "run", STAND, ["--set", "name=../x"], "field 'name': must be a safe file name"),
    ("name_absolute", "run", STAND, ["--set", "name=/tmp/x"], "field 'name': must be a safe file name"),
    ("name_empty", "run", STAND, ["--set", "name=''"], "field 'name': must be a safe file name"),
    ("out_is_file", "run", STAND, ["--out", "{tmp}/a_file"], "field '--out': is a file"),
    ("out_under_file", "run", STAND, ["--out", "{tmp}/a_file/run"], "field '--out': lies under the file"),
    ("out_unwritable", "run", STAND, ["--out", "/proc/bfc_drake_no/run"], "field '--out': not writable"),
    ("compare_out_subfolder_is_file", "compare", BFC, ["--out", "{tmp}/cmp"],
     "field '--out': is a file"),
    # -- bench and the command line's own arguments
    ("bench_duration_negative", "bench", STAND, ["--duration", "-1"],
     "field '--duration': must be greater than 0"),
    ("bench_duration_zero", "bench", STAND, ["--duration", "0"],
     "field '--duration': must be greater than 0"),
    ("bench_duration_nan", "bench", STAND, ["--duration", "nan"], "field '--duration': must be finite"),
    ("bench_duration_inf", "bench", STAND, ["--duration", "inf"], "field '--duration': must be finite"),
    ("bench_duration_below_time_step", "bench", STAND, ["--duration", "1e-6"],
     "field '--duration': must be at least one time_step"),
    ("bench_duration_too_long", "bench", STAND, ["--duration", "1e6"],
     "field '--duration': must be at most 3600 s"),
    ("bench_repeats_zero", "bench", STAND, ["--repeats", "0"], "field '--repeats': must be at least 1"),
    ("bench_plant_steps_zero", "bench", STAND, ["--plant-steps", "0"],
     "field '--plant-steps': must be at least 1"),
    ("bench_repeats_too_many", "bench", STAND, ["--repeats", "1000000"],
     "field '--repeats': must be at most 100000"),
    ("bench_repeats_not_int", "bench", STAND, ["--repeats", "x"], "field '--repeats': invalid int value"),
    ("bench_all_and_scenario", "bench", STAND, ["--all"], "field '--all': runs the paper scenarios"),
    ("bench_json_is_folder", "bench", STAND, ["--json", "{tmp}/cmp"], "field '--json': is a folder"),
    ("bench_json_under_file", "bench", STAND, ["--json", "{tmp}/a_file/bench.json"],
     "field '--json': lies under the file"),
    ("bench_json_no_folder", "bench", STAND, ["--json", "{tmp}/missing/bench.json"],
     "field '--json': its folder"),
    ("run_unknown_option", "run", STAND, ["--bogus"], "unrecognized arguments: --bogus"),
    # -- compare: its errors on stderr
    ("compare_bad_baseline", "compare", BFC, ["--set", "baseline.gains_mode=bogus"],
     "field 'baseline.gains_mode': unknown mode"),
    ("compare_not_bfc", "compare", STAND, [], "field 'stabilizer': compare needs"),
]


def _main(capsys, argv):
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, err
    assert "Traceback" not in err, err
    return lines[0]


def test_corpus_is_large_and_distinct():
    assert len(CASES) >= 40
    assert len({c[0] for c in CASES}) == len(CASES)
    assert len({(c[1], c[2], tuple(c[3])) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_by_name(case, tmp_path, capsys, monkeypatch):
    name, command, scenario, extra, words = case
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "cmp").mkdir()
    (tmp_path / "cmp" / "bfc").write_text("a file where compare writes a folder\n")
    if scenario in FILES:
        (tmp_path / scenario).write_bytes(FILES[scenario])
        scenario = tmp_path / scenario
    argv = [command, scenario, *[a.replace("{tmp}", str(tmp_path)) for a in extra]]
    if command != "bench" and "--out" not in extra:
        argv += ["--out", tmp_path / "out"]
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = _main(capsys, argv)
    assert code == 2, (out, err)
    line = _one_error_line(err)
    assert words in line, line
    assert str(scenario) in line or "bfc-drake" in line, line
    assert "error" not in out.lower(), out  # stdout carries no error
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "bad input must not start a run"
    assert not (tmp_path / "cmp" / "feet_damping").exists()


@pytest.mark.parametrize("override, words", [
    # the BFC's equilibrium needs the CoM over the feet
    ("initial.com=[0.2, 0, 0.78]",
     "field 'initial.com, contacts[*].position, contacts[*].friction': controller design failed: "
     "no contact wrench distribution"),
    # positive, but not positive definite to the LQR's tolerance
    ("stabilizer.p_contact=1e-300",
     "field 'stabilizer.p_contact': controller design failed: P is not positive definite"),
], ids=["no_equilibrium", "P_not_positive_definite"])
def test_design_failure_names_fields(tmp_path, capsys, override, words):
    out = tmp_path / "out"
    code, stdout, err = _main(capsys, ["run", BFC, "--no-record", "--set", override, "--out", out])
    assert code == 2, err
    line = _one_error_line(err)
    assert f"error: {BFC}: {words}" in line, line
    assert not out.exists(), "a refused design leaves no run folder"


def _check_truthful(out: Path) -> dict:
    m = json.loads((out / "metrics.json").read_text())
    assert not list(out.glob(".metrics.json*")), "temporary file left behind"
    with np.load(out / "log.npz") as log:
        assert log["t"][-1] == pytest.approx(m["duration_s"], abs=1e-9), "log must reach the end"
    assert (out / "plots" / "com_error_x.png").is_file()
    assert m["verdict"] == metrics.verdict_key(m)
    return m


@pytest.mark.parametrize("blocked, kind", [("log.npz", "dir"), ("plots", "file"),
                                            ("scenario.yaml", "dir"), ("metrics.json", "dir")])
def test_output_failure_is_exit_1_and_not_completed(tmp_path, capsys, blocked, kind):
    """A name the run writes, taken by something else: exit 1, and metrics.json says so."""
    out = tmp_path / "out"
    out.mkdir()
    if kind == "dir":
        (out / blocked).mkdir()
    else:
        (out / blocked).write_text("in the way")
    code, stdout, err = _main(capsys, ["run", STAND, "--no-record", "--set", "duration=0.02",
                                       "--out", out])
    assert code == 1, err
    assert f"writing {blocked}" in _one_error_line(err)
    assert f"ERROR (writing {blocked}" in stdout
    assert not list(out.glob(".metrics.json*")), "temporary file left behind"
    if blocked != "metrics.json":
        m = json.loads((out / "metrics.json").read_text())
        assert m["completed"] is False and f"writing {blocked}" in m["error"]
        assert m["verdict"] == "error"


def test_rerun_cleans_what_the_run_owns_and_logs_the_final_state(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "plots").mkdir(parents=True)
    (out / "plots" / "old.png").write_bytes(b"old")
    for stale in ("recording.html", "metrics.json", "log.npz"):
        (out / stale).write_text("stale")
    (out / "notes.txt").write_text("mine")
    code, stdout, err = _main(capsys, ["run", STAND, "--no-record", "--set", "duration=0.2",
                                       "--out", out])
    assert code == 0, err
    assert not (out / "recording.html").exists() and not (out / "plots" / "old.png").exists()
    assert (out / "notes.txt").read_text() == "mine", "only what the run owns is removed"
    m = _check_truthful(out)
    assert m["completed"] and m["duration_s"] == pytest.approx(0.2)
    with np.load(out / "log.npz") as log:
        assert len(log["t"]) == 201 and log["t"][-1] == pytest.approx(0.2)
        final = np.linalg.norm(log["com_error"][-1])
    assert m["com_error_final_m"] == pytest.approx(final)
    assert stdout.startswith("stand_two_feet: STOOD 0.20 s")


def test_coarse_step_logs_the_final_state(tmp_path, capsys):
    """time_step = control_period = 0.1: the final CoM error is the one at t = 0.2."""
    out = tmp_path / "out"
    code, _, err = _main(capsys, [
        "run", STAND, "--no-record", "--out", out, "--set", "duration=0.2", "--set", "time_step=0.1",
        "--set", "control_period=0.1", "--set", "contacts[0].damping=4000",
        "--set", "contacts[1].damping=4000"])
    assert code == 0, err
    m = _check_truthful(out)
    with np.load(out / "log.npz") as log:
        np.testing.assert_allclose(log["t"], [0.0, 0.1, 0.2])
        assert m["com_error_final_m"] == pytest.approx(np.linalg.norm(log["com_error"][2]))
    # no sample after the first two steps: the CoP statistics are unknown, not zero
    assert m["contacts"]["RF"]["cop_margin_min_m"] is None


def test_fall_at_t0_writes_plots(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, _ = _main(capsys, ["run", STAND, "--no-record", "--set", "duration=0.1",
                                     "--set", "monitor.com_height_min=10", "--out", out])
    assert code == 0
    m = _check_truthful(out)
    assert m["fell"] and m["fall_time_s"] == 0.0 and m["verdict"] == "fell"
    assert "FELL at 0.00 s" in stdout


def test_verdict_counts_lost_contact_and_sliding_as_failures():
    base = {"scenario": "s", "completed": True, "fell": False, "duration_s": 5.0,
            "com_error_max_m": 0.001, "com_error_final_m": 0.0005}
    ok = {"cop_margin_min_m": 0.05, "friction_ratio_max": 0.1, "lost_contact": False, "slid": False}
    stood = dict(base, contacts={"RF": ok, "LF": ok})
    assert metrics.verdict_key(stood) == "stood" and "STOOD 5.00 s" in verdict(stood, None)
    lost = dict(base, contacts={"RF": dict(ok, lost_contact=True), "LF": dict(ok, lost_contact=True)})
    assert metrics.verdict_key(lost) == "lost_contact"
    assert verdict(lost, None).startswith("s: FAILED 5.00 s (lost contact RF,LF)")
    slid = dict(base, contacts={"RF": dict(ok, slid=True, friction_ratio_max=2013.0), "LF": ok})
    assert metrics.verdict_key(slid) == "slid"
    assert verdict(slid, None).startswith("s: FAILED 5.00 s (slid RF)")
    assert "STOOD" not in verdict(slid, None)
    interrupted = dict(base, completed=False, interrupted=True, signal="SIGINT", duration_s=0.5)
    assert metrics.verdict_key(interrupted) == "interrupted"
    assert verdict(interrupted, None).startswith("s: INTERRUPTED (SIGINT) at 0.50 s")
    nan = dict(stood, contacts={"RF": dict(ok, cop_margin_min_m=math.nan, friction_ratio_max=None)})
    assert "nan" not in verdict(nan, None)


# --------------------------------------------------------------------------- signals

def _start(tmp_path, *args):
    return subprocess.Popen([sys.executable, "-m", "bfc_drake.cli", *map(str, args)], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_during_run_writes_everything(tmp_path, sig):
    out = tmp_path / "out"
    p = _start(tmp_path, "run", STAND, "--no-record", "--set", "duration=2", "--out", out)
    try:
        for line in p.stderr:  # the first progress line: the simulation has started
            if line.startswith("  t ="):
                break
        p.send_signal(sig)
        stdout, rest = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 128 + sig, rest
    assert "Traceback" not in rest
    assert len([line for line in rest.splitlines() if line.startswith("error:")]) == 1, rest
    m = _check_truthful(out)
    assert m["completed"] is False and m["interrupted"] is True and m["verdict"] == "interrupted"
    assert m["signal"] == sig.name and 0 < m["duration_s"] < 2
    assert (out / "scenario.yaml").is_file()
    assert f"INTERRUPTED ({sig.name})" in stdout


def _handles_sigterm(pid: int) -> bool:
    """Whether the process catches SIGTERM (Python alone does not: `interrupt.install()` does)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
def test_sigint_during_import_has_no_traceback(tmp_path):
    out = tmp_path / "out"
    p = _start(tmp_path, "run", STAND, "--no-record", "--set", "duration=5", "--out", out)
    deadline = time.monotonic() + 30
    while not _handles_sigterm(p.pid):  # the handlers are in: the pydrake import follows
        assert p.poll() is None and time.monotonic() < deadline
        time.sleep(0.002)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "Traceback" not in err, err
    assert [line for line in err.splitlines() if line.startswith("error:")] == [
        "error: interrupted by SIGINT before a run started"], err
    assert not out.exists()


def test_first_signal_is_recorded_second_raises_outside_a_run():
    import os

    from bfc_drake.loop import interrupt

    restore = interrupt.install()
    try:
        os.kill(os.getpid(), signal.SIGTERM)  # handled at the next bytecode: recorded only
        time.sleep(0.01)
        assert interrupt.requested() == signal.SIGTERM
        with interrupt.protected():
            os.kill(os.getpid(), signal.SIGINT)  # inside a run: still only recorded
            time.sleep(0.01)
        with pytest.raises(interrupt.Interrupted):
            os.kill(os.getpid(), signal.SIGINT)  # a further one outside a run: at once
            time.sleep(0.01)
        assert interrupt.requested() == signal.SIGTERM  # the first one decides the exit code
    finally:
        restore()
    assert interrupt.requested() is None, "restore() forgets the signal"
    assert signal.getsignal(signal.SIGINT) is not interrupt._handler


def test_interruptible_raises_at_the_first_signal_even_inside_a_run():
    import os
    import threading

    from bfc_drake.loop import interrupt

    restore = interrupt.install()
    try:
        with interrupt.protected(), pytest.raises(interrupt.Interrupted):
            with interrupt.interruptible():
                os.kill(os.getpid(), signal.SIGINT)  # the first one: at once
                time.sleep(1.0)
                raise AssertionError("not interrupted")
    finally:
        restore()
    restore = interrupt.install()
    try:  # a thread's block is no interruptible one: the handler runs in the main thread
        seen = []

        def build():
            with interrupt.interruptible():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
                seen.append(interrupt.requested())

        with interrupt.protected():
            worker = threading.Thread(target=build)
            worker.start()
            worker.join()
        assert seen == [signal.SIGINT]
    finally:
        restore()


def test_signal_before_the_build_writes_an_interrupted_folder(tmp_path):
    """A signal before the build: nothing is built, and the folder says interrupted at t = 0."""
    import os

    from bfc_drake.config.loading import load_scenario
    from bfc_drake.loop import interrupt, simulate

    scenario = load_scenario(STAND, ["duration=0.2", "record=false"])
    restore = interrupt.install()
    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)
        result = simulate.run(scenario, tmp_path / "out", progress=False)
    finally:
        restore()
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["interrupted"] and m["build_interrupted"] and not m["completed"]
    assert m["duration_s"] == 0.0 and m["signal"] == "SIGINT"
    assert m["verdict"] == result.metrics["verdict"] == "interrupted"
    assert (tmp_path / "out" / "scenario.yaml").is_file()
    assert not (tmp_path / "out" / "log.npz").exists(), "no diagram, no log"
    assert result.handles is None


def _signal_during_build(tmp_path, scenario, signals, after_s):
    """Start `run scenario`, wait for its build to start (its progress line) and `after_s`
    more, send `signals` (10 ms apart): (exit code, seconds from the first signal to the
    exit, stdout, stderr, metrics)."""
    out = tmp_path / "out"
    # --no-cache: the session's design cache would load the reference in a second
    p = _start(tmp_path, "run", scenario, "--no-record", "--no-cache", "--out", out)
    try:
        for line in p.stderr:
            if line.startswith("  building the diagram"):
                break
        time.sleep(after_s)
        assert p.poll() is None, "the build ended before the signal"
        t0 = time.monotonic()
        for sig in signals:
            p.send_signal(sig)
            time.sleep(0.01)
        stdout, rest = p.communicate(timeout=120)
        elapsed = time.monotonic() - t0
    finally:
        p.kill()
    return p.returncode, elapsed, stdout, rest, json.loads((out / "metrics.json").read_text())


@pytest.mark.parametrize("signals, after_s", [((signal.SIGINT,), 0.5), ((signal.SIGINT,), 2.0),
                                              ((signal.SIGINT, signal.SIGINT), 3.0)],
                         ids=["early", "reference", "twice"])
def test_signal_during_a_motion_build_exits_within_2s(tmp_path, signals, after_s):
    """Scenario (e)'s build with the design cache off (the IK and designs in its first
    second, then its reference's integration and tables: about 5 s on an idle machine)
    stops within 2 s of a signal, and its folder says so. The signal comes 0.5, 2 and 3 s
    into the build: a later one may find the build done and the run simulating."""
    code, elapsed, stdout, err, m = _signal_during_build(
        tmp_path, ROOT / "scenarios" / "e_hand_on_table.yaml", signals, after_s)
    assert code == 130, err
    assert elapsed < 2.0, f"exited {elapsed:.2f} s after the signal"
    assert "Traceback" not in err, err
    assert [line for line in err.splitlines() if line.startswith("error:")] == [
        "error: interrupted by SIGINT; the run folder holds the run up to then "
        "(metrics.json: interrupted: true)"], err
    assert m["interrupted"] and m["build_interrupted"] and m["verdict"] == "interrupted"
    assert m["duration_s"] == 0.0 and m["wall_time_s"] >= after_s
    assert "INTERRUPTED (SIGINT) at 0.00 s" in stdout


def test_slid_and_lost_contact_from_the_log():
    """slid: a loaded contact's friction ratio reached 0.99 μ; an unloaded one does not count."""
    from types import SimpleNamespace

    from bfc_drake.config.schema import Scenario
    from bfc_drake.robot.humanoid import CONTACTS

    scenario = Scenario(duration=0.01)
    scenario.contacts[0].friction = 0.5
    t = np.arange(11) * 1e-3
    wt = np.zeros((11, 2, 6))
    wt[:, :, 2] = 380.0                  # both feet loaded
    wt[:, 0, 0] = 0.2 * 380.0            # RF: ratio 0.2 < μ = 0.5
    wt[5, 0, 0] = 0.496 * 380.0          # RF at t = 5 ms: 0.992 μ: slides
    wt[:, 1, 0] = 0.3 * 380.0            # LF: ratio 0.3 < μ = 1
    wt[7, 1, 2], wt[7, 1, 0] = 0.5, 10.0  # LF unloaded at 7 ms: ratio 20, but lost, not slid
    fz = wt[:, :, 2]
    log = {"t": t, "com_error": np.zeros((11, 3)), "wrench_true": wt,
           "cop": np.stack([-wt[:, :, 4] / fz, wt[:, :, 3] / fz], axis=-1),
           "friction_ratio": np.hypot(wt[:, :, 0], wt[:, :, 1]) / fz,
           "slip": np.zeros((11, 2, 2)), "slip_velocity": np.zeros((11, 2)),
           "internal_force": np.zeros(11)}
    # the station's contact records (`plant.contacts.Contact`), the fields the metrics read
    contacts = {c.name: SimpleNamespace(half_size=CONTACTS[c.name].half_size, friction=c.friction)
                for c in scenario.contacts}
    handles = SimpleNamespace(contact_names=["RF", "LF"], contacts=contacts, stabilizer=None, info={})
    m = metrics.compute_metrics(scenario, handles, log, fell=False, fall_time=None, fall_reason=None,
                                completed=True, wall_time=1.0, build_time=1.0, events=[],
                                controller="test", sim_time=0.01)
    rf, lf = m["contacts"]["RF"], m["contacts"]["LF"]
    assert rf["slid"] and not rf["lost_contact"] and rf["friction"] == 0.5
    assert lf["lost_contact"] and not lf["slid"] and lf["friction_ratio_max"] == pytest.approx(20.0)
    assert metrics.verdict_key(m) == "lost_contact"
    m["contacts"]["LF"]["lost_contact"] = False
    assert metrics.verdict_key(m) == "slid"
    wt[5, 0, 0] = 0.49 * 380.0  # 0.98 μ: sticks
    m = metrics.compute_metrics(scenario, handles, dict(log, friction_ratio=np.hypot(
        wt[:, :, 0], wt[:, :, 1]) / fz), fell=False, fall_time=None, fall_reason=None,
        completed=True, wall_time=1.0, build_time=1.0, events=[], controller="test", sim_time=0.01)
    assert not m["contacts"]["RF"]["slid"]
