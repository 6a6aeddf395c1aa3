"""Batches on Dask (`bfc_drake.batch`): the atlas's bisection, batch = serial metrics, failures
contained, a bad scheduler refused, `reproduce --quick` end to end (README "Batches")."""

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bfc_drake.batch.atlas import PushBisection, search_in_process
from bfc_drake.batch.claims import CLAIMS, TABLE_II, Missing, RunFacts, evaluate_claims
from bfc_drake.batch.reproduce import CONTROLLER_LABELS, EXPERIMENTS
from bfc_drake.batch.tasks import (
    STATUS_DONE,
    STATUS_RAISED,
    STATUS_TIMED_OUT,
    STATUS_WORKER_DIED,
    ScenarioTask,
    metrics_differences,
    run_scenario_task,
)

ROOT = Path(__file__).resolve().parents[1]


def cli(*args, cwd=ROOT, timeout=600):
    return subprocess.run([sys.executable, "-m", "bfc_drake.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def _error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.strip()]


# --------------------------------------------------------------------------- bisection (no Drake)

@pytest.mark.parametrize("threshold, resolution, max_push", [
    (317.0, 10.0, 500.0), (0.0, 10.0, 500.0), (9.99, 10.0, 500.0), (250.0, 10.0, 500.0),
    (123.4, 1.0, 640.0), (499.0, 25.0, 500.0),
])
def test_bisection_finds_a_known_threshold_to_the_resolution(threshold, resolution, max_push):
    b = PushBisection(max_push, resolution)
    calls = []

    def survives(key, m):
        calls.append(m)
        return m <= threshold

    search_in_process({"cell": b}, survives)
    assert b.done and b.error is None
    assert b.lo <= threshold < b.hi, (b.lo, b.hi)
    assert b.hi - b.lo <= resolution + 1e-9
    assert b.at_bracket_top == (threshold >= b.max_push - resolution)
    assert len(calls) <= math.ceil(math.log2(b.max_push / resolution))
    assert len(set(calls)) == len(calls), "a magnitude probed twice"


def test_bisection_survives_the_whole_bracket():
    b = PushBisection(300.0, 20.0)
    search_in_process({"cell": b}, lambda key, m: True)
    assert b.at_bracket_top and b.lo == 280.0 and b.hi == 300.0


def test_bisection_of_many_cells_at_once_keeps_them_apart():
    thresholds = {("bfc", 0.2, a): 50.0 + 3.7 * a for a in range(0, 360, 45)}
    cells = {k: PushBisection(2000.0, 10.0) for k in thresholds}
    search_in_process(cells, lambda key, m: m <= thresholds[key])
    for k, b in cells.items():
        assert b.lo <= thresholds[k] < b.hi and b.hi - b.lo <= 10.0


def test_metrics_differences_sees_the_last_digit_and_skips_wall_times():
    a = {"com_error_max_m": 0.05252617863028825, "wall_time_s": 5.4, "contacts": {"RF": {"cop": [0.1, 0.2]}}}
    b = json.loads(json.dumps(a))
    b["wall_time_s"] = 9.9
    assert metrics_differences(a, b) == []
    b["contacts"]["RF"]["cop"][1] = math.nextafter(0.2, 1.0)
    assert metrics_differences(a, b) == ["contacts.RF.cop.[1]: 0.2 != 0.20000000000000004"]


# --------------------------------------------------------------------------- claims (no Drake)

def test_every_claim_is_judged_or_not_measured_from_metrics():
    def run(fell=False, ratio=0.1, margin=0.01, slid=False, contacts=("RF", "LF")):
        m = {"fell": fell, "fall_time_s": 1.0 if fell else None, "completed": not fell,
             "verdict": "fell" if fell else "stood", "duration_s": 5.0, "com_error_max_m": 0.05,
             "com_error_final_m": 0.002, "contacts": {n: {
                 "friction_ratio_max": ratio, "cop_margin_min_m": margin, "slid": slid,
                 "slip_final_m": 0.0, "lost_contact": False} for n in contacts}}
        return RunFacts(m, 0.001, 0.003, {n: 0.01 for n in contacts})

    four = ("RF", "LF", "RH", "LH")
    runs = {(e, c): run(contacts=four if e in ("b", "c") else ("RF", "LF"))
            for e in ("a", "a_k50", "a_k70", "a_rigid", "b", "c") for c in ("bfc", "feet_damping")}
    runs[("a", "feet_damping")] = run(fell=True)
    rows = evaluate_claims(runs)
    assert [r["id"] for r in rows] == [c.id for c in CLAIMS]
    by_id = {r["id"]: r for r in rows}
    assert by_id["A1"]["judged"]["bfc"]["verdict"] == "reproduces"
    assert by_id["A2"]["judged"]["feet_damping"]["verdict"] == "reproduces"  # the baseline fell
    assert by_id["A6"]["judged"]["bfc"]["verdict"] == "reproduces"  # 0.1 <= 0.176
    assert "constrained" not in by_id["A1"]["judged"], "no constrained run was planned"
    # A planned run that did not run: not measured, never a verdict.
    planned = set(runs) | {("b", "constrained")}
    rows = evaluate_claims(runs, planned)
    b4 = {r["id"]: r for r in rows}["B4"]["judged"]
    assert b4["constrained"]["verdict"] == "not measured"
    assert b4["bfc"]["verdict"] == "does not reproduce"  # 0.1 against Table II's 0.19-0.37
    assert set(TABLE_II) == {"b", "c"}
    with pytest.raises(Missing):
        CLAIMS[0].evaluate({}, "bfc")


# --------------------------------------------------------------------------- the runner (Drake, Dask)

def _short_scenario_yaml(duration=0.3):
    from bfc_drake.config.loading import dump_scenario, load_scenario

    return dump_scenario(load_scenario(ROOT / "scenarios/stand_two_feet.yaml",
                                       [f"duration={duration}", "record=false"]))


def _dies_or_runs(task):
    """A task function whose worker dies when the task asks for it."""
    if task.info.get("die"):
        os._exit(3)
    return run_scenario_task(task)


@pytest.mark.slow
def test_failures_are_results_and_the_batch_finishes(tmp_path):
    import cloudpickle

    from bfc_drake.batch.runner import BatchCluster, run_tasks, summarize, summary_lines

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import tests/
    good = _short_scenario_yaml(0.3)
    tasks = [
        ScenarioTask("raises", "duration: fast\n", out_dir=str(tmp_path / "raises")),
        ScenarioTask("times_out", good, ("duration=20",), str(tmp_path / "times_out"), wall_time_limit=1.5),
        ScenarioTask("stands", good, out_dir=str(tmp_path / "stands")),
    ]
    with BatchCluster(workers=2) as cluster:
        results = run_tasks(tasks, cluster, task_function=_dies_or_runs, progress=False)
        # The dying worker in a batch of its own: Dask fails every task that was on that
        # worker when it died, so a task sharing it would race with it.
        results += run_tasks([ScenarioTask("dies", good, out_dir=str(tmp_path / "dies"), info={"die": True})],
                             cluster, task_function=_dies_or_runs, progress=False)
        # The cluster goes on after it (its nanny restarts the worker).
        after = run_tasks([ScenarioTask("after", good, out_dir=str(tmp_path / "after"))], cluster,
                          task_function=_dies_or_runs, progress=False)
    assert after[0].status == STATUS_DONE and after[0].verdict == "stood"
    by_key = {r.key: r for r in results}
    assert by_key["raises"].status == STATUS_RAISED
    assert "field 'duration'" in by_key["raises"].error and "raises" in by_key["raises"].error
    timed = by_key["times_out"]
    assert timed.status == STATUS_TIMED_OUT and timed.verdict == "timed_out"
    # Stopped by its wall-time limit, short of its 20 s. How far it got depends on the
    # machine's load (a loaded CI worker may not finish the first step within 1.5 s), so
    # the check is that the files say where it stopped, not that it got far.
    assert 0 <= timed.metrics["duration_s"] < 20
    on_disk = json.loads((tmp_path / "times_out" / "metrics.json").read_text())
    assert on_disk["timed_out"] is True and on_disk["completed"] is False
    assert on_disk["duration_s"] == timed.metrics["duration_s"]
    logged = np.load(tmp_path / "times_out" / "log.npz")["t"]
    assert logged[-1] == pytest.approx(on_disk["duration_s"], abs=1e-9)
    assert by_key["dies"].status == STATUS_WORKER_DIED
    assert by_key["stands"].status == STATUS_DONE and by_key["stands"].verdict == "stood"
    summary = summarize(results)
    listed = {p["key"] for p in summary["not_stood"]}
    assert listed == {"raises", "times_out", "dies"}
    text = "\n".join(summary_lines(summary))
    assert "raises: raised" in text and "times_out: timed_out" in text and "dies: worker_died" in text


@pytest.mark.slow
def test_batch_metrics_equal_a_serial_run_to_the_last_digit(tmp_path):
    sets = ["--set", "duration=0.65", "--no-record"]  # through the push's start (0.5 s)
    batch = cli("batch", "scenarios/a_two_feet_push.yaml", "scenarios/stand_two_feet.yaml",
                "--workers", "2", "--out", tmp_path / "batch", *sets)
    assert batch.returncode == 0, batch.stderr[-3000:]
    for name, scenario in (("a_two_feet_push", "scenarios/a_two_feet_push.yaml"),
                           ("stand_two_feet", "scenarios/stand_two_feet.yaml")):
        serial = cli("run", scenario, "--out", tmp_path / "serial" / name, *sets)
        assert serial.returncode == 0, serial.stderr[-3000:]
        a = json.loads((tmp_path / "serial" / name / "metrics.json").read_text())
        b = json.loads((tmp_path / "batch" / name / "metrics.json").read_text())
        assert a["com_error_max_m"] is not None
        assert metrics_differences(a, b) == []
    summary = json.loads((tmp_path / "batch" / "batch.json").read_text())
    returned = {r["key"]: r["metrics"] for r in summary["results"]}
    on_disk = json.loads((tmp_path / "batch" / "a_two_feet_push" / "metrics.json").read_text())
    assert metrics_differences(returned["a_two_feet_push"], on_disk) == []


@pytest.mark.parametrize("address, what", [
    ("not-an-address", "not a scheduler address"),
    ("tcp://127.0.0.1:99999", "out of range"),
    ("tcp://127.0.0.1:1", "cannot connect to the scheduler at tcp://127.0.0.1:1 within 1 s"),
])
def test_bad_scheduler_exits_2_with_one_line(tmp_path, address, what):
    r = cli("reproduce", "--quick", "--scheduler", address, "--connect-timeout", "1",
            "--out", tmp_path / "out", timeout=120)
    assert r.returncode == 2, r.stderr[-2000:]
    lines = _error_lines(r.stderr)
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("error: ") and "'--scheduler'" in lines[0] and what in lines[0]
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "out" / "runs").exists()


@pytest.mark.slow
def test_reproduce_quick_writes_every_file_and_names_every_claim(tmp_path):
    out = tmp_path / "reproduce"
    r = cli("reproduce", "--quick", "--workers", "2", "--no-record", "--set", "duration=0.6", "--out", out)
    assert r.returncode == 0, r.stderr[-3000:]
    report = json.loads((out / "report.json").read_text())
    md = (out / "report.md").read_text()
    assert report["quick"] is True
    assert [c["id"] for c in report["claims"]] == [c.id for c in CLAIMS]
    for claim in CLAIMS:
        assert f'"{claim.quote}"' in md, claim.id
        row = next(c for c in report["claims"] if c["id"] == claim.id)
        assert row["judged"], claim.id
        for judged in row["judged"].values():
            assert judged["verdict"] in ("reproduces", "does not reproduce")  # every run ran
    experiments = {e.key for e in EXPERIMENTS}
    assert {"a", "a_k50", "a_k70", "a_rigid", "a_rigid_k50", "a_rigid_k70", "b", "c"} == experiments
    runs = {(x["experiment"], x["controller"]): x for x in report["runs"]}
    assert {e for e, _ in runs} == experiments
    for exp in EXPERIMENTS:
        assert {(exp.key, c) for c in exp.controllers if c != "constrained"} <= set(runs)
        assert ((exp.key, "mpc") in runs) == (not exp.key.startswith("a_rigid"))
    for exp in EXPERIMENTS:
        constrained = ROOT / "scenarios" / f"{exp.scenario}_constrained.yaml"
        assert ((exp.key, "constrained") in runs) == constrained.is_file()
    for x in runs.values():
        assert (out / x["run_dir"] / "metrics.json").is_file()
        assert f"]({x['run_dir']})" in md
        assert x["duration_s"] == pytest.approx(0.6)
    for f in report["figures"]:
        assert (out / f["file"]).stat().st_size > 1000 and f"]({f['file']})" in md
    names = {f["file"] for f in report["figures"]}
    for fig in (3, 4, 5, 6, 7, 8):
        assert any(re.match(rf"fig{fig}_", n) for n in names), fig
    assert "## Table II" in md and len(report["table_ii"]) == 8
    assert report["controllers"] == list(CONTROLLER_LABELS) and "Plan: bfc-drake reproduce: 29 run(s)" in md
    header = next(line for line in md.splitlines() if line.startswith("| # | § | claim"))
    assert header.endswith(" | ".join(CONTROLLER_LABELS.values()) + " |")


@pytest.mark.slow
def test_atlas_writes_its_files(tmp_path):
    out = tmp_path / "atlas"
    r = cli("atlas", "scenarios/a_two_feet_push.yaml", "--controllers", "bfc,feet_damping",
            "--directions", "2", "--resolution", "200", "--max-push", "400", "--duration", "0.55",
            "--workers", "2", "--out", out)
    assert r.returncode == 0, r.stderr[-3000:]
    atlas = json.loads((out / "atlas.json").read_text())
    assert atlas["directions_deg"] == [0.0, 180.0] and atlas["controllers"] == ["bfc", "feet_damping"]
    assert len(atlas["cells"]) == 4 and atlas["runs"] == 4  # one probe (200 N) per cell
    for cell in atlas["cells"]:
        probe = cell["probes"][0]
        assert probe["magnitude_n"] == 200.0 and cell["error"] is None
        assert cell["max_survived_n"] == (200.0 if probe["survived"] else 0.0)
    limits = {d["direction_deg"]: d for d in atlas["capture_limit"]["directions"]}
    assert sorted(limits) == [0.0, 180.0] and atlas["overrides"] == []
    for d in limits.values():  # scenario (a): 0.115 m to the toe and to the heel, friction not binding
        assert d["limit_n"] == pytest.approx(373, abs=1) and d["binding"] == "capture_point"
        assert d["friction_limit_n"] == d["limit_n"]
    md = (out / "atlas.md").read_text()
    assert "| bfc | 20 % |" in md and "| feet_damping | 20 % |" in md
    assert "| capture-point limit (ankle strategy) | - | 373 | 373 | 373 | 373 | |" in md
    for cell in atlas["cells"]:
        value, limit = cell["max_survived_n"], limits[cell["direction_deg"]]["limit_n"]
        assert f" {value:g} ({value / limit:.2f}) |" in md, (value, limit)
    for png in ("atlas_polar.png", "atlas_heatmap.png"):
        assert (out / png).stat().st_size > 1000
    # --resume at a finer resolution: the 200 N probes are the same runs (reused, not run
    # again), and each cell's bisection goes on from them (one more probe: 100 or 300 N).
    first = {(c["controller"], c["direction_deg"]): c["probes"][0] for c in atlas["cells"]}
    stamps = {k: (out / p["run_dir"] / "metrics.json").stat().st_mtime_ns for k, p in first.items()}
    r = cli("atlas", "scenarios/a_two_feet_push.yaml", "--controllers", "bfc,feet_damping",
            "--directions", "2", "--resolution", "100", "--max-push", "400", "--duration", "0.55",
            "--workers", "2", "--out", out, "--resume")
    assert r.returncode == 0, r.stderr[-3000:]
    resumed = json.loads((out / "atlas.json").read_text())
    assert resumed["reused_probes"] == 4 and resumed["runs"] == 8
    for cell in resumed["cells"]:
        key = (cell["controller"], cell["direction_deg"])
        assert cell["probes"][0] == first[key]
        assert cell["probes"][1]["magnitude_n"] == (300.0 if first[key]["survived"] else 100.0)
    for k, p in first.items():  # not run again
        assert (out / p["run_dir"] / "metrics.json").stat().st_mtime_ns == stamps[k]


def _synthetic_atlas(max_survived: dict) -> dict:
    """An atlas.json as `atlas` wrote it before the capture-point limit: {(controller, direction):
    max survived} of scenario (a) at one stiffness error, no probe run."""
    controllers = sorted({c for c, _ in max_survived})
    angles = sorted({a for _, a in max_survived})
    cells = [{"controller": c, "stiffness_error": 0.2, "direction_deg": a, "max_survived_n": v,
              "first_failure_n": v + 20.0, "at_bracket_top": False, "error": None, "failed_probe": None,
              "probes": []} for (c, a), v in max_survived.items()]
    return {"scenario": "a_two_feet_push", "scenario_file": "scenarios/a_two_feet_push.yaml",
            "command": "bfc-drake atlas scenarios/a_two_feet_push.yaml --set sensor_noise.seed=2",
            "controllers": controllers, "stiffness_errors": [0.2], "directions_deg": angles,
            "resolution_n": 20.0, "max_push_n": 480.0, "duration_s": 4.0, "criterion": "stood",
            "survives_verdicts": ["stood"], "pushes": [{"body": "pelvis", "start": 0.5, "duration": 0.1}],
            "runs": 0, "wall_time_s": 0.0, "cluster": "none", "cells": cells}


def test_render_atlas_adds_the_limit_to_an_old_atlas(tmp_path):
    """`render_atlas` on an atlas.json without `capture_limit`: the limit from its scenario (found in
    the repository from any folder), each cell's fraction, the plots; the json gets the limit."""
    from bfc_drake.batch.atlas import render_atlas

    old = _synthetic_atlas({("bfc", 0.0): 280.0, ("bfc", 90.0): 60.0, ("feet_damping", 0.0): 300.0,
                            ("feet_damping", 90.0): 160.0})
    source = tmp_path / "old" / "atlas.json"
    source.parent.mkdir()
    source.write_text(json.dumps(old))
    out = tmp_path / "new"
    result = render_atlas(source, out)
    assert json.loads(source.read_text()) == old  # the source untouched
    written = json.loads((out / "atlas.json").read_text())
    assert written == result and written["rendered_from"] == str(source)
    limits = {d["direction_deg"]: d["limit_n"] for d in written["capture_limit"]["directions"]}
    assert limits[0.0] == pytest.approx(373, abs=1) and limits[90.0] == pytest.approx(535, abs=1)
    md = (out / "atlas.md").read_text()
    assert (f"| bfc | 20 % | 280 ({280 / limits[0.0]:.2f}) | 60 ({60 / limits[90.0]:.2f}) | 60 | 170 | 0.11 |"
            in md)
    assert "| capture-point limit (ankle strategy) | - | 373 | 535 | 373 | 454 | |" in md
    assert "friction limit |" not in md and "in no direction here" in md
    assert "feet_damping: feet damping (baseline)" in md
    for png in ("atlas_polar.png", "atlas_heatmap.png"):
        assert (out / png).stat().st_size > 1000
    # Rendered again in place, from the json that now has the limit: the same report.
    again = render_atlas(out / "atlas.json")
    assert again["capture_limit"] == written["capture_limit"] and (out / "atlas.md").read_text() == md


def test_atlas_bad_controller_exits_2(tmp_path):
    r = cli("atlas", "scenarios/a_two_feet_push.yaml", "--controllers", "bfc,nope", "--out", tmp_path / "a")
    assert r.returncode == 2, r.stderr[-2000:]
    lines = _error_lines(r.stderr)
    assert len(lines) == 1 and "'--controllers'" in lines[0] and "nope" in lines[0]


@pytest.mark.slow
def test_atlas_points_each_probe_at_its_own_folder(tmp_path):
    """Two probes of one cell, 0.001 N apart: each its own folder, and atlas.json's run_dir holds
    that probe's run (its push, its verdict)."""
    from bfc_drake.config.loading import load_scenario

    out = tmp_path / "atlas"
    r = cli("atlas", "scenarios/a_two_feet_push.yaml", "--controllers", "bfc", "--directions", "1",
            "--resolution", "0.001", "--max-push", "0.004", "--duration", "0.1", "--workers", "1",
            "--out", out)
    assert r.returncode == 0, r.stderr[-3000:]
    plan = [line for line in r.stderr.splitlines() if line.startswith("bfc-drake atlas: ")]
    assert len(plan) == 1 and "up to 2 run(s), 0.2 s simulated" in plan[0], r.stderr[-2000:]
    (cell,) = json.loads((out / "atlas.json").read_text())["cells"]
    probes = cell["probes"]
    assert [p["magnitude_n"] for p in probes] == [0.002, 0.003]
    assert len({p["run_dir"] for p in probes}) == 2
    for p in probes:
        folder = out / p["run_dir"]
        pushes = load_scenario(folder / "scenario.yaml").pushes
        assert pushes and all(math.hypot(*push.force[:2]) == p["magnitude_n"] for push in pushes), pushes
        assert json.loads((folder / "metrics.json").read_text())["verdict"] == p["verdict"]


def _sigint_batch(tmp_path, to_group: bool):
    """`batch` of four short runs on one worker, SIGINT once the first run's folder is written:
    (exit code, batch.json)."""
    import signal
    import time

    out = tmp_path / "batch"
    p = subprocess.Popen([sys.executable, "-m", "bfc_drake.cli", "batch", *["stand_two_feet"] * 4,
                          "--workers", "1", "--no-record", "--set", "duration=0.2", "--out", str(out)],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while not (out / "stand_two_feet" / "metrics.json").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        (os.killpg if to_group else os.kill)(p.pid, signal.SIGINT)
        stdout, stderr = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    return p.returncode, stdout, stderr, json.loads((out / "batch.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("to_group", [False, True], ids=["main_process", "process_group"])
def test_interrupted_batch_reports_what_its_folders_hold(tmp_path, to_group):
    """Run by run, batch.json says what the folder holds: a run that finished (or was stopped)
    has its metrics there, to the last digit; a cancelled one has no run of this batch."""
    code, stdout, stderr, report = _sigint_batch(tmp_path, to_group)
    assert code == 130, stderr[-3000:]
    results = report["results"]
    assert len(results) == 4
    assert results[0]["status"] == STATUS_DONE and results[0]["metrics"]["verdict"] == "stood"
    statuses = {r["status"] for r in results}
    assert statuses <= {STATUS_DONE, "cancelled"} and "cancelled" in statuses, statuses
    for r in results:
        metrics = Path(r["run_dir"]) / "metrics.json"
        if r["status"] == "cancelled":
            assert not metrics.exists(), f"{r['key']}: cancelled, but its folder holds a run"
            assert f"{r['key']}: CANCELLED" in stdout
        else:
            assert metrics_differences(r["metrics"], json.loads(metrics.read_text())) == []
            assert r["metrics"]["verdict"] in ("stood", "interrupted")
    by_verdict = report["summary"]["by_verdict"]
    assert sum(by_verdict.values()) == 4
    assert by_verdict.get("cancelled", 0) == sum(r["status"] == "cancelled" for r in results)


@pytest.mark.slow
def test_bench_batch_writes_its_report_to_json(tmp_path):
    """`bench --batch N --json F`: the speed-up's report in F (as the JSON line has it)."""
    report = tmp_path / "speedup.json"
    r = cli("bench", "scenarios/stand_two_feet.yaml", "--batch", "1", "--duration", "0.05", "--workers", "1",
            "--json", report, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    line = json.loads(next(x for x in r.stdout.splitlines() if x.startswith('{"batch_bench"')))
    assert json.loads(report.read_text()) == line
    assert line["batch_bench"]["runs"] == 1 and line["batch_bench"]["identical_metrics"] is True
    plans = [x for x in r.stderr.splitlines() if x.startswith("bfc-drake bench --batch")]
    assert len(plans) == 2 and all("1 run(s), 0.05 s simulated" in x for x in plans), r.stderr[-2000:]


@pytest.mark.slow
def test_interrupted_atlas_points_at_every_folder_it_wrote(tmp_path):
    """SIGINT once a probe is written: every run folder under runs/ is named by exactly one
    probe (or a cell's failed probe) of atlas.json, with its verdict; a probe not run names none."""
    import signal
    import time

    out = tmp_path / "atlas"
    p = subprocess.Popen([sys.executable, "-m", "bfc_drake.cli", "atlas", "scenarios/a_two_feet_push.yaml",
                          "--controllers", "bfc", "--directions", "2", "--resolution", "50",
                          "--max-push", "400", "--duration", "0.2", "--workers", "1", "--out", str(out)],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while not list(out.glob("runs/**/metrics.json")) and time.monotonic() < deadline:
            time.sleep(0.02)
        p.send_signal(signal.SIGINT)
        _, stderr = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 130, stderr[-3000:]
    cells = json.loads((out / "atlas.json").read_text())["cells"]
    named = [(q["run_dir"], q["verdict"]) for c in cells for q in c["probes"]]
    named += [(c["failed_probe"]["run_dir"], None) for c in cells if c["failed_probe"]]
    pointed = [d for d, _ in named if d is not None]
    assert len(pointed) == len(set(pointed))
    on_disk = sorted(str(m.parent.relative_to(out)) for m in out.glob("runs/**/metrics.json"))
    assert sorted(pointed) == on_disk and on_disk
    for run_dir, verdict in named:
        if run_dir is not None and verdict is not None:
            assert json.loads((out / run_dir / "metrics.json").read_text())["verdict"] == verdict
