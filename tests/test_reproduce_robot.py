"""`bfc-drake reproduce --robot`: the experiments of another robot from its scenario folder,
the stiffness variants of (a) as its (a) with their model error, what the report says of
the experiments it has no file for; a robot without (a) and an unknown preset refused
(no simulation)."""

from pathlib import Path

import pytest

from bfc_drake import cli
from bfc_drake.batch import reproduce
from bfc_drake.batch.claims import BASELINE, BFC, CONSTRAINED, MPC, REGULATED
from bfc_drake.resources import SCENARIOS_DIR, preset_names


def test_humanoid_experiments_are_the_papers():
    assert reproduce.robot_experiments(reproduce.DEFAULT_ROBOT, SCENARIOS_DIR) is reproduce.EXPERIMENTS


@pytest.mark.parametrize("robot", [r for r in preset_names() if r != reproduce.DEFAULT_ROBOT])
def test_robot_experiments_come_from_its_folder(robot):
    experiments = {e.key: e for e in reproduce.robot_experiments(robot, SCENARIOS_DIR)}
    folder = SCENARIOS_DIR / robot
    for exp in reproduce.EXPERIMENTS:  # each experiment with a file of the robot's, or a variant of (a)
        has_file = (folder / f"{exp.scenario}.yaml").is_file()
        assert (exp.key in experiments) == (has_file or exp.key in reproduce.STIFFNESS_VARIANTS), exp.key
    assert {"a", "a_k50", "a_k70"} <= set(experiments)
    assert not {"a_rigid", "a_rigid_k50", "a_rigid_k70", "c"} & set(experiments)  # no file for them
    assert experiments["a"].scenario == f"{robot}/{reproduce.SCENARIO_A}"
    assert experiments["a"].tuned_by == f"{robot}/{reproduce.SCENARIO_A}"  # its siblings, not the humanoid's


def test_robot_plan_runs_its_own_files_with_the_variants_model_error():
    experiments = reproduce.robot_experiments("jvrc1", SCENARIOS_DIR)
    tasks, scenarios = reproduce.plan(SCENARIOS_DIR, Path("out"), quick=True, experiments=experiments)
    assert {e for e, _ in scenarios} == {"a", "a_k50", "a_k70", "b"}
    assert {c for _, c in scenarios} == {BFC, REGULATED, MPC, BASELINE}  # no constrained file on JVRC-1
    for s in scenarios.values():
        assert s.robot.preset == "jvrc1"
        assert s.duration == reproduce.QUICK_DURATION_S
    errors = {e: s.model_error.stiffness for (e, c), s in scenarios.items() if c == BFC}
    assert errors == {"a": 0.2, "a_k50": 0.5, "a_k70": 0.7, "b": 0.2}
    assert scenarios[("a_k50", BFC)].name == "jvrc1_a_two_feet_push_k50"
    # The pushes are the robot's (a)'s, not the humanoid's 250 N.
    assert scenarios[("a", BFC)].pushes[0].force[0] == pytest.approx(174.0)
    assert {t.info["tuning"] for t in tasks} == {None}  # the MPC on its defaults: no sibling file
    assert CONSTRAINED not in {c for _, c in scenarios}


def test_robot_report_names_the_robot_and_the_experiments_not_run():
    report = {"title": "t", "command": "c", "date_utc": "d", "quick": True, "durations_s": [1.5],
              "cluster": "fake", "batch_wall_time_s": 1.0, "robot": "g1",
              "not_on_robot": ["a_rigid", "c"], "controllers": [BFC], "tuning": {},
              "criteria": {"table_ii_relative_tolerance": 0.2}, "claims": [], "table_ii": [],
              "figures": [], "runs": [], "summary": {"tasks": 0, "by_verdict": {}, "not_stood": []}}
    md = reproduce.report_markdown(report)
    assert "Robot: the preset `g1`, its scenarios `scenarios/g1/`" in md
    assert "not run: (a_rigid), (c)." in md
    assert "Robot:" not in reproduce.report_markdown(report | {"robot": reproduce.DEFAULT_ROBOT})


def test_robot_without_scenario_a_is_refused(tmp_path):
    (tmp_path / "robot_x").mkdir()
    with pytest.raises(ValueError, match="no scenario \\(a\\) for robot 'robot_x'"):
        reproduce.robot_experiments("robot_x", tmp_path)


def test_unknown_robot_option_is_refused_with_its_field(tmp_path, capsys):
    code = cli.main(["reproduce", "--quick", "--robot", "nope", "--out", str(tmp_path / "r")])
    assert code == 2
    (line,) = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert line.startswith("error: bfc-drake reproduce: field '--robot': invalid choice: 'nope'")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("robot", preset_names())
def test_every_robots_plan_validates_before_any_run(robot):
    """Each variant of each experiment is validated in the plan (`compare.controller_variants`):
    TALOS's (b) weighs its split's torques, which the baseline refuses, so its variant takes
    the default weights, and the BFCs (the MPC's too) keep the file's."""
    experiments = reproduce.robot_experiments(robot, SCENARIOS_DIR)
    tasks, scenarios = reproduce.plan(SCENARIOS_DIR, Path("out"), quick=True, experiments=experiments)
    assert len(tasks) == len(scenarios) > 0
    if robot == "talos":
        torques = {c: s.split_weights[3:] for (e, c), s in scenarios.items() if e == "b"}
        assert torques[BFC] == torques[REGULATED] == torques[MPC] == [1.0e4] * 3
        assert torques[BASELINE] == [1.0] * 3
