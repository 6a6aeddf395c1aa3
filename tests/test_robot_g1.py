"""The Unitree G1 preset (`bfc_drake/robots/g1.yaml`): a URDF of `example-robot-data`.

Its record loads (mass, contacts, actuators with the URDF's effort limits, the model's
collisions dropped and waist locked, the package mapped from the pip distribution's
data folder), the sole plates' welds read the robot's weight as F/T sensors when it
stands still, a preset whose model's distribution is not installed is bad input naming
the pip extra, and the two-feet stand's and scenario (a)'s closed loops (2 s each).
"""

import importlib.metadata
import json
from pathlib import Path

import numpy as np
import pytest
from robot_stands import fresh_robot_caches, locked_stand_readings, run_metrics

from bfc_drake import cli
from bfc_drake.robot.presets import load_preset

ROOT = Path(__file__).resolve().parents[1]
STAND = ROOT / "scenarios" / "g1" / "stand_two_feet.yaml"
A_PUSH = STAND.with_name("a_two_feet_push.yaml")
GRAVITY = 9.81


def test_the_preset_loads_the_model_with_its_sole_plates():
    robot = load_preset("g1")
    plant = robot.make_controller_plant()
    ctx = plant.CreateDefaultContext()
    # The URDF's 33.34 kg and two 0.05 kg sole plates; no palms (the hands are rubber balls).
    assert plant.CalcTotalMass(ctx) == pytest.approx(33.34114202 + 2 * robot.plate_mass, abs=1e-6)
    assert [plant.get_body(i).name() for i in plant.GetFloatingBaseBodies()] == ["pelvis"]
    assert list(robot.contacts) == ["RF", "LF"]
    # The legs and arms (6 + 7 a side); the waist locked.
    assert plant.num_actuators() == 26 and plant.num_velocities() == 6 + 26
    limits = {plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(i).effort_limit()
              for i in plant.GetJointActuatorIndices()}
    assert limits["left_hip_pitch_joint"] == 88.0 and limits["right_knee_joint"] == 139.0
    assert limits["left_ankle_pitch_joint"] == 35.0 and limits["right_wrist_yaw_joint"] == 5.0
    for spec in robot.contacts.values():
        weld = plant.GetJointByName(spec.weld)
        assert weld.type_name() == "weld" and weld.parent_body().name() == spec.limb
    # The face between the foot's collision spheres.
    assert robot.contacts["RF"].size == (0.17, 0.06)
    assert robot.model_path().is_file()


def test_the_seed_mirrors_the_roll_and_yaw_joints():
    seed = load_preset("g1").seed_angles()
    assert seed["left_knee_joint"] == seed["right_knee_joint"] == 0.70
    assert seed["left_shoulder_roll_joint"] == -seed["right_shoulder_roll_joint"] == 0.2


def test_the_plate_welds_read_the_weight_standing_still():
    """With its joints locked (a rigid robot on its two compliant feet, SAP), after the
    contacts settle the two F/T readings' normal forces sum to the robot's weight."""
    wrenches, mass = locked_stand_readings(STAND, 1.0)
    assert wrenches[:, 2].sum() == pytest.approx(mass * GRAVITY, rel=1e-3)
    np.testing.assert_allclose(wrenches[0, 2], wrenches[1, 2], rtol=0.02)  # a symmetric stance


def _without_example_robot_data(monkeypatch) -> None:
    real = importlib.metadata.distribution

    def distribution(name):
        if name == "example-robot-data":
            raise importlib.metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(importlib.metadata, "distribution", distribution)


def test_a_preset_whose_distribution_is_not_installed_is_refused(tmp_path, monkeypatch, capsys):
    """Without `example-robot-data` (the pip extra `robots`): exit 2, one `error:` line naming
    the preset, the distribution and the extra; no traceback, no run folder."""
    _without_example_robot_data(monkeypatch)
    with fresh_robot_caches():
        code = cli.main(["run", str(STAND), "--no-record", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.splitlines() == [
        f"error: {STAND}: field 'robot.preset': preset 'g1' (bfc_drake/robots/g1.yaml): the model's "
        "package 'example-robot-data': the pip distribution 'example-robot-data' is not installed "
        "(pip install 'bfc-drake[robots]')"]
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_the_robots_command_says_a_preset_is_not_installed(monkeypatch, capsys):
    """`bfc-drake robots` still lists every preset; one whose model is missing says why."""
    _without_example_robot_data(monkeypatch)
    assert cli.main(["robots", "--json"]) == 0
    listed = {s["preset"]: s for s in json.loads(capsys.readouterr().out)}
    assert "mass_kg" in listed["jvrc1"] and "pip install 'bfc-drake[robots]'" in listed["g1"]["not_installed"]
    assert cli.main(["robots"]) == 0
    assert "  not installed: the model's package 'example-robot-data'" in capsys.readouterr().out


@pytest.mark.slow
def test_the_bfc_stand_stands(tmp_path, capsys):
    """G1 under the paper's BFC with (a)'s gains and the torque layer's λ 100 (at (a)'s 200 a
    170 Hz hip-pitch oscillation) stands (2 s; over 5 s measured CoM error 0.8 mm, CoP
    margins 19 mm, friction 0.58)."""
    m = run_metrics(capsys, STAND, tmp_path / "run", "duration=2.0")
    assert m["verdict"] == "stood"
    assert m["com_error_max_m"] <= 0.002
    assert all(c["cop_margin_min_m"] >= 0.010 for c in m["contacts"].values())


@pytest.mark.slow
def test_the_regulated_bfc_takes_scenario_a_push(tmp_path, capsys):
    """(a) on G1: 87.2 N for 0.1 s, the same fraction (0.80) of its capture-point limit as (a)'s
    250 N of the humanoid's. The regulated BFC stands, nothing sliding (2 s; over 5 s measured
    CoM error 61.3 mm at most, 2.9 mm at the end, friction 0.34)."""
    m = run_metrics(capsys, A_PUSH, tmp_path / "run", "duration=2.0", "internal_forces.mode=regulated")
    assert m["verdict"] == "stood" and m["com_error_max_m"] <= 0.065
    assert all(c["friction_ratio_max"] < 0.5 for c in m["contacts"].values())


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured: under the paper's BFC (eq. 2, the measured wrenches as the internal forces) the right "
    "foot's friction ratio reaches μ at 1.385 s (1.005; slip 2.2 mm at most, 0.4 mm at the end), "
    "the CoM back within 4.0 mm; the regulated BFC stands (friction 0.34)"))
def test_the_papers_bfc_takes_scenario_a_push(tmp_path, capsys):
    m = run_metrics(capsys, A_PUSH, tmp_path / "run", "duration=2.0")
    assert m["verdict"] == "stood"
