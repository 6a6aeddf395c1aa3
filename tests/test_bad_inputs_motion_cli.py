"""Bad input around a scenario's `motion:` block and the command-line options that meet it,
refused before any work (README "Exit codes", "Motion"), and a batch's folders that an
earlier batch left.

Each refusal: exit 2, exactly one `error:` line naming the field (the option with its
dashes where an option caused it), no traceback, no output folder. The cases: `tune` on a
scenario with a motion (its baseline cannot follow one), every field of
`motion.touch_down` with or without contact events, a `split_cop_margin` the split would
ignore, a `--duration` that ends before the motion, and a bad `--controllers` for each
command that takes it. All are refused while loading and checking, before any build.
"""

import dataclasses as dc
import json
import signal
from pathlib import Path

import pytest
from test_bad_inputs_commands import assert_refused, folder_contents, run_cli  # the shared refusal checks

from bfc_drake.batch import runner
from bfc_drake.batch.tasks import STATUS_CANCELLED, ScenarioTask
from bfc_drake.config.loading import load_scenario
from bfc_drake.config.motion import CoMKeyframeConfig, motion_end
from bfc_drake.loop import interrupt

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
STAND = str(SCENARIOS / "stand_two_feet.yaml")
PUSH = str(SCENARIOS / "a_two_feet_push.yaml")
TABLE = str(SCENARIOS / "b_four_table_push.yaml")
SHIFT = str(SCENARIOS / "d_weight_shift.yaml")  # a motion without contact events
HAND = str(SCENARIOS / "e_hand_on_table.yaml")  # a motion with contact events and a push
SINGLE = str(SCENARIOS / "f_single_support.yaml")  # a motion with contact events
TD = "motion.touch_down"


def _run(scenario, *sets):
    """`run SCENARIO --no-record --set ...` (its --out added by the test)."""
    return ["run", scenario, "--no-record", *[a for s in sets for a in ("--set", s)]]


CASES = [
    # tune runs the feet-damping baseline, which follows no motion.
    ("tune_motion", ["tune", SHIFT], "motion", ["cannot follow the scenario's motion"]),
    ("tune_motion_events", ["tune", SINGLE], "motion", ["cannot follow the scenario's motion"]),
    # motion.touch_down, without contact events (d) and with them (f).
    ("td_negative", _run(SHIFT, f"{TD}.touch_force=-5", f"{TD}.debounce=-1"), f"{TD}.touch_force",
     ["must be a positive number", "got -5"]),
    ("td_debounce_negative", _run(SHIFT, f"{TD}.debounce=-1"), f"{TD}.debounce",
     ["must be a positive number"]),
    ("td_debounce_long", _run(SHIFT, f"{TD}.debounce=1e6"), f"{TD}.debounce",
     ["shorter than touch_down.timeout = 2 s", "missed"]),
    ("td_debounce_long_events", _run(SINGLE, f"{TD}.debounce=2.5"), f"{TD}.debounce",
     ["shorter than touch_down.timeout = 2 s"]),
    ("td_timeout_below_debounce", _run(SHIFT, f"{TD}.timeout=0.01"), f"{TD}.debounce",
     ["shorter than touch_down.timeout = 0.01 s"]),
    ("td_timeout_zero", _run(SINGLE, f"{TD}.timeout=0"), f"{TD}.timeout", ["must be a positive number"]),
    ("td_timeout_long", _run(SHIFT, f"{TD}.timeout=1e4"), f"{TD}.timeout", ["at most 600 s"]),
    ("td_force_heavy", _run(SHIFT, f"{TD}.touch_force=1e4"), f"{TD}.touch_force",
     ["at most the robot's weight, 755 N", "got 10000"]),
    ("td_force_negative_events", _run(SINGLE, f"{TD}.touch_force=-5"), f"{TD}.touch_force",
     ["must be a positive number"]),
    ("td_release_negative", _run(SHIFT, f"{TD}.release_force=-1"), f"{TD}.release_force",
     ["must be a positive number or 0"]),
    ("td_release_above_touch", _run(SINGLE, f"{TD}.release_force=25"), f"{TD}.release_force",
     ["must lie in [0, touch_force = 10.0)"]),
    ("td_height_zero", _run(SHIFT, f"{TD}.height_tolerance=0"), f"{TD}.height_tolerance",
     ["must be a positive number"]),
    ("td_height_wide", _run(SHIFT, f"{TD}.height_tolerance=0.5"), f"{TD}.height_tolerance",
     ["at most 0.15 m, the highest lift"]),
    ("td_lateral_wide", _run(SINGLE, f"{TD}.lateral_tolerance=0.2"), f"{TD}.lateral_tolerance",
     ["at most 0.115 m", "largest sole or palm"]),
    # split_cop_margin beside a split that has no CoP regions.
    ("split_cop_margin_least_norm", _run(PUSH, "internal_forces.split_cop_margin=0.01"),
     "internal_forces.split_cop_margin", ["applies to the min_friction split only", "split: least_norm"]),
    ("split_cop_margin_zero_motion", _run(SHIFT, "internal_forces.split_cop_margin=0"),
     "internal_forces.split_cop_margin", ["applies to the min_friction split only"]),
    # split_load: each field in its range, and only beside the least_norm split.
    ("split_load_threshold", _run(SHIFT, "split_load.threshold=1.5"), "split_load.threshold",
     ["must lie in [0, 1)", "mean normal load", "got 1.5"]),
    ("split_load_floor", _run(PUSH, "split_load.floor=0"), "split_load.floor", ["must lie in (0, 1)"]),
    ("split_load_margin", _run(SHIFT, "split_load.friction_margin=1.0"), "split_load.friction_margin",
     ["must lie in [0, 1)", "got 1.0"]),
    ("split_load_facets", _run(SHIFT, "split_load.facets=2"), "split_load.facets", ["integer ≥ 3"]),
    ("split_load_input_power", _run(SHIFT, "split_load.input_power=9"), "split_load.input_power",
     ["must lie in [0, 8]", "got 9"]),
    ("split_load_input_power_no_threshold", _run(PUSH, "split_load.input_power=2"), "split_load.input_power",
     ["set threshold > 0"]),
    ("split_load_min_friction", _run(PUSH, "split=min_friction", "split_load.threshold=0.5"), "split_load",
     ["weighs the least_norm split", "split: min_friction"]),
    # --duration shorter than the motion: the option's, not the file's keyframes.
    ("bench_duration", ["bench", SHIFT, "--duration", "0.1"], "--duration",
     ["0.1 s ends before the scenario's motion (its path ends at 4.5 s)"]),
    ("bench_duration_in_motion", ["bench", SHIFT, "--duration", "4"], "--duration",
     ["4 s ends before the scenario's motion"]),
    ("bench_duration_events", ["bench", SINGLE, "--duration", "9"], "--duration",
     ["its path ends at 13 s"]),
    ("bench_controllers_duration", ["bench", SHIFT, "--controllers", "bfc,regulated", "--duration", "1"],
     "--duration", ["ends before the scenario's motion"]),
    ("bench_batch_duration", ["bench", SHIFT, "--batch", "2", "--duration", "1"], "--duration",
     ["1 s ends before the scenario's motion"]),
    ("bench_duration_long", ["bench", SHIFT, "--duration", "1e9"], "--duration", ["at most 3600 s"]),
    ("atlas_duration", ["atlas", HAND, "--controllers", "bfc", "--duration", "1"], "--duration",
     ["1 s ends before the scenario's motion (its path ends at 9.4 s)"]),
    # --controllers, for every command that takes it: named, and never `<command line>`.
    ("compare_controllers", ["compare", "--controllers", "bfc,lqr"], "--controllers",
     ["bfc-drake compare: ", "got 'bfc,lqr'"]),
    ("compare_controllers_twice", ["compare", "--controllers", "bfc,bfc"], "--controllers",
     ["bfc-drake compare: "]),
    ("compare_controllers_motion", ["compare", SHIFT, "--controllers", "bfc,constrained"], "--controllers",
     ["constrained cannot follow the scenario's motion"]),
    ("bench_controllers", ["bench", "--controllers", "bfc,lqr"], "--controllers", ["bfc-drake bench: "]),
    ("bench_controllers_motion", ["bench", SHIFT, "--controllers", "feet_damping", "--duration", "5"],
     "--controllers", ["feet_damping cannot follow the scenario's motion"]),
    ("reproduce_controllers", ["reproduce", "--controllers", "bfc,lqr"], "--controllers",
     ["bfc-drake reproduce: "]),
    ("atlas_controllers", ["atlas", "--controllers", "bfc,lqr"], "--controllers", ["lqr"]),
    ("atlas_controllers_motion", ["atlas", HAND, "--controllers", "constrained"], "--controllers",
     ["constrained cannot follow the scenario's motion"]),
]


@pytest.mark.parametrize("argv, field, fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_refused_by_name_before_any_work(tmp_path, capsys, monkeypatch, argv, field, fragments):
    monkeypatch.chdir(tmp_path)  # bench's default --json and every default --out are under it
    out = [] if argv[0] == "bench" else ["--out", tmp_path / "out"]
    code, lines = run_cli(capsys, *argv, *out)
    assert_refused(code, lines, field, *fragments)
    assert folder_contents(tmp_path) == []


@pytest.mark.parametrize("scenario, overrides", [
    (TABLE, ["split=min_friction", "internal_forces.split_cop_margin=0.03"]),
    (SHIFT, [f"{TD}.touch_force=755", f"{TD}.release_force=0", f"{TD}.debounce=1.9",
             f"{TD}.height_tolerance=0.15", f"{TD}.lateral_tolerance=0.115", f"{TD}.timeout=600"]),
    (SINGLE, []), (HAND, []),
    (SHIFT, ["split_load.threshold=0.999", "split_load.floor=0.999", "split_load.friction_margin=0.999",
             "split_load.facets=3", "split_load.input_power=8"]),
], ids=["split_cop_margin_min_friction", "touch_down_at_its_bounds", "f", "e", "split_load_at_its_bounds"])
def test_accepted_at_the_bounds(scenario, overrides):
    load_scenario(scenario, overrides)


def test_motion_end_is_its_last_event_or_its_path():
    s = load_scenario(SINGLE)
    names = [c.name for c in s.contacts]
    assert motion_end(s.motion, names) == (pytest.approx(13.0), "its path ends")
    short = dc.replace(s.motion, keyframes=[CoMKeyframeConfig(name="k", duration=1.0)])
    assert motion_end(short, names) == (pytest.approx(9.9), "its contact event 'place_right' ends")


# --------------------------------------------------------------------------- a batch's stale folders

def _stale_run(folder: Path) -> None:
    """An earlier batch's finished run in `folder` (another duration), and a file of the user's."""
    (folder / "plots").mkdir(parents=True)
    (folder / "plots" / "com_error_x.png").write_bytes(b"png")
    metrics = {"completed": True, "verdict": "stood", "duration_s": 5.0}
    (folder / "metrics.json").write_text(json.dumps(metrics))
    (folder / "scenario.yaml").write_text("duration: 5.0\n")
    (folder / "log.npz").write_bytes(b"npz")
    (folder / "notes.txt").write_text("mine")


def test_planning_clears_what_an_earlier_run_left(tmp_path):
    """Before any run starts, each task's folder is cleared of what a run owns; other files stay
    and a folder not there yet is not made."""
    old, new = tmp_path / "old", tmp_path / "new"
    _stale_run(old)
    runner.plan_tasks([ScenarioTask(key=k, scenario_yaml="", out_dir=str(tmp_path / k))
                       for k in ("old", "new")])
    assert folder_contents(old) == ["notes.txt"]
    assert not new.exists()


def test_batch_interrupted_before_a_run_leaves_no_finished_looking_folder(tmp_path, monkeypatch):
    """A batch interrupted before its run starts reports it cancelled; its folder, which held
    an earlier batch's finished run, now holds no run at all (and the summary's run is not
    read back from it)."""
    folder = tmp_path / "batch" / "stand_two_feet"
    _stale_run(folder)
    task = ScenarioTask(key="stand_two_feet", scenario_yaml="", out_dir=str(folder))
    monkeypatch.setattr(interrupt, "requested", lambda: signal.SIGINT)  # the signal came before it started
    (result,) = runner.run_serially([task], progress=False)
    assert result.status == STATUS_CANCELLED and result.metrics is None
    assert not (folder / "metrics.json").exists()
    assert folder_contents(folder) == ["notes.txt"]
    assert runner.result_on_disk(task, since=0.0) is None
