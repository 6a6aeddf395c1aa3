"""The TALOS preset (`bfc_drake/robots/talos.yaml`): a URDF of `example-robot-data`.

Its record loads (mass, contacts, the model's transmission actuators completed with the
URDF's effort limits, mimic tags and collisions dropped, torso, head and grippers
locked), its seed names the joints with the side in the middle (`leg_{side}_4_joint`),
the plates' welds read the robot's weight as F/T sensors when it stands still, and the
two-feet stand's and scenario (a)'s closed loops (2 s each).
"""

from pathlib import Path

import numpy as np
import pytest
from robot_stands import locked_stand_readings, run_metrics

from bfc_drake.robot.presets import load_preset

ROOT = Path(__file__).resolve().parents[1]
STAND = ROOT / "scenarios" / "talos" / "stand_two_feet.yaml"
A_PUSH = STAND.with_name("a_two_feet_push.yaml")
GRAVITY = 9.81


def test_the_preset_loads_the_model_with_its_plates():
    robot = load_preset("talos")
    plant = robot.make_controller_plant()
    ctx = plant.CreateDefaultContext()
    # The URDF's 90.27 kg and four 0.05 kg contact plates.
    assert plant.CalcTotalMass(ctx) == pytest.approx(90.27219 + 4 * robot.plate_mass, abs=1e-4)
    assert [plant.get_body(i).name() for i in plant.GetFloatingBaseBodies()] == ["base_link"]
    assert list(robot.contacts) == ["RF", "LF", "RH", "LH"]
    # The legs and arms, one actuator each: the model's transmissions (legs, arm joints 1-5)
    # and the record's (arm joints 6 and 7, a differential in the URDF).
    assert plant.num_actuators() == 26 and plant.num_velocities() == 6 + 26
    joints = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    assert len(set(joints)) == 26
    limits = {plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(i).effort_limit()
              for i in plant.GetJointActuatorIndices()}
    assert limits["leg_left_4_joint"] == 300.0 and limits["arm_right_7_joint"] == 6.6
    for spec in robot.contacts.values():
        weld = plant.GetJointByName(spec.weld)
        assert weld.type_name() == "weld" and weld.parent_body().name() == spec.limb
    # The sole: the model's collision box of leg_*_6_link.
    assert robot.contacts["RF"].size == (0.21, 0.13)


def test_the_seed_names_the_joints_with_the_side_in_the_middle():
    seed = load_preset("talos").seed_angles()
    assert seed["leg_left_4_joint"] == seed["leg_right_4_joint"] == 0.859395
    assert seed["arm_left_1_joint"] == -seed["arm_right_1_joint"] == 0.25847  # mirrored
    assert seed["arm_left_4_joint"] == seed["arm_right_4_joint"] == -0.525366
    assert not any("{side}" in name for name in seed)


def test_the_plate_welds_read_the_weight_standing_still():
    """With its joints locked (a rigid robot on its two compliant feet, SAP), after the
    contacts settle the two F/T readings' normal forces sum to the robot's weight."""
    wrenches, mass = locked_stand_readings(STAND, 1.0)
    assert wrenches[:2, 2].sum() == pytest.approx(mass * GRAVITY, rel=1e-3)
    np.testing.assert_allclose(wrenches[0, 2], wrenches[1, 2], rtol=0.02)  # a symmetric stance


@pytest.mark.slow
def test_the_bfc_stand_stands(tmp_path, capsys):
    """TALOS under the paper's BFC with (a)'s gains and the torque layer's λ 100 (at (a)'s 200 a
    170 Hz arm and hip-roll oscillation) stands (2 s; over 5 s measured CoM error 0.3 mm, CoP
    margins 60 mm, friction 0.27)."""
    m = run_metrics(capsys, STAND, tmp_path / "run", "duration=2.0")
    assert m["verdict"] == "stood"
    assert m["com_error_max_m"] <= 0.002
    assert all(c["cop_margin_min_m"] >= 0.040 for c in m["contacts"].values())


@pytest.mark.slow
def test_the_regulated_bfc_takes_scenario_a_push(tmp_path, capsys):
    """(a) on TALOS: 252 N for 0.1 s, the same fraction (0.80) of its capture-point limit as (a)'s
    250 N of the humanoid's. The regulated BFC stands, nothing sliding (2 s; over 5 s measured
    CoM error 68.0 mm at most, 4.3 mm at the end, friction 0.30)."""
    m = run_metrics(capsys, A_PUSH, tmp_path / "run", "duration=2.0", "internal_forces.mode=regulated")
    assert m["verdict"] == "stood" and m["com_error_max_m"] <= 0.075
    assert all(c["friction_ratio_max"] < 0.5 for c in m["contacts"].values())


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured: under the paper's BFC (eq. 2, the measured wrenches as the internal forces) the feet's "
    "opposed lateral forces grow after the push (+-208 N at 0.65 s, +-409 N at 0.68 s, 444 N of load "
    "a foot), the hip rolls saturate at their 160 N·m at 0.648 s, then the arms and the other leg "
    "joints; both feet lose contact by 0.8 s and the robot falls at 1.07 s; the regulated BFC stands"))
def test_the_papers_bfc_takes_scenario_a_push(tmp_path, capsys):
    m = run_metrics(capsys, A_PUSH, tmp_path / "run", "duration=1.5")
    assert m["verdict"] == "stood"
