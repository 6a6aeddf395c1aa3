"""The robot as data: the `Robot` record, its presets and the scenario's `robot:` block.

The humanoid preset holds the numbers the package had as module constants (below,
copied as they were); a scenario without a `robot:` block is the humanoid; the record
adds to a plant what a model lacks (a contact frame given as a pose, actuators, a URDF
without its mimic tags); and no subpackage reads the humanoid's module constants.
"""

import ast
import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant

from bfc_drake.config.loading import dump_scenario, load_scenario
from bfc_drake.config.schema import RobotConfig, Scenario
from bfc_drake.resources import PACKAGE_XML
from bfc_drake.robot import humanoid
from bfc_drake.robot.posture import nominal_positions
from bfc_drake.robot.presets import load_preset, preset_names
from bfc_drake.robot.record import ContactSpec, Robot

PACKAGE = Path(__file__).resolve().parents[1] / "bfc_drake"

# The humanoid's module constants before the presets (robot/humanoid.py, robot/contact_model.py).
ROBOT_URL = "package://bfc_models/humanoid.sdf"
BASE_BODY = "pelvis"
SOLE_SIZE = (0.23, 0.13)
PALM_SIZE = (0.105, 0.135)
CONTACTS = {  # name: (kind, body, frame, weld, size)
    "RF": ("sole", "r_sole", "RF_contact", "r_ankle_ft", SOLE_SIZE),
    "LF": ("sole", "l_sole", "LF_contact", "l_ankle_ft", SOLE_SIZE),
    "RH": ("palm", "r_palm", "RH_contact", "r_wrist_ft", PALM_SIZE),
    "LH": ("palm", "l_palm", "LH_contact", "l_wrist_ft", PALM_SIZE),
}
HALF_SITTING = {"hip_pitch": -0.35, "knee": 0.70, "ankle_pitch": -0.35, "shoulder_pitch": 0.1,
                "shoulder_roll": 0.15, "elbow": -0.4}
REACHING_ARM = {"shoulder_pitch": -0.7, "shoulder_roll": 0.1, "elbow": -0.9, "wrist_pitch": 1.0}
CONSTANTS = ("CONTACTS", "BASE_BODY", "HALF_SITTING", "REACHING_ARM", "SOLE_SIZE", "PALM_SIZE", "ROBOT_URL")


def test_the_humanoid_preset_is_the_former_constants():
    robot = load_preset("humanoid")
    assert robot.model_url == ROBOT_URL
    assert robot.package_xmls == (str(PACKAGE_XML.resolve()),)
    assert robot.base_body == BASE_BODY
    assert list(robot.contacts) == list(CONTACTS)  # the order of the reach's pairs
    for name, (kind, body, frame, weld, size) in CONTACTS.items():
        spec = robot.contacts[name]
        assert (spec.name, spec.kind, spec.body, spec.frame, spec.weld, spec.size) == (
            name, kind, body, frame, weld, size)
        assert spec.side == body[0] and spec.frame_pose is None
    assert robot.posture_seed == HALF_SITTING and robot.reaching_arm == REACHING_ARM
    assert robot.actuated_joints == () and not robot.drop_mimic_tags
    # The compatibility names are the preset's (equal, not the same object: the robot tests that
    # uninstall example-robot-data clear the presets' cache, and a later load makes a new record).
    assert humanoid.HUMANOID == robot
    assert (humanoid.ROBOT_URL, humanoid.BASE_BODY, humanoid.SOLE_SIZE, humanoid.PALM_SIZE) == (
        ROBOT_URL, BASE_BODY, SOLE_SIZE, PALM_SIZE)
    assert humanoid.CONTACTS == robot.contacts
    assert humanoid.HALF_SITTING == HALF_SITTING and humanoid.REACHING_ARM == REACHING_ARM


@pytest.mark.parametrize("reaching", [(), ("r",), ("r", "l")])
def test_the_seed_is_the_former_mirrored_posture(reaching):
    """`nominal_positions` sets, bit for bit, what the former loop over the sides set."""
    robot = load_preset("humanoid")
    plant = robot.make_controller_plant()
    ctx = plant.CreateDefaultContext()
    for side in ("r", "l"):
        sign = 1.0 if side == "l" else -1.0
        posture = dict(HALF_SITTING, **(REACHING_ARM if side in reaching else {}))
        for joint, value in posture.items():
            name = f"{side}_{joint}"
            if plant.HasJointNamed(name):
                plant.GetJointByName(name).set_angle(ctx, value * sign if "roll" in joint else value)
    plant.SetFreeBodyPose(ctx, plant.GetBodyByName(BASE_BODY), RigidTransform([0.0, 0.0, 0.7]))
    np.testing.assert_array_equal(nominal_positions(robot, plant, 0.7, reaching), plant.GetPositions(ctx))


def test_presets_and_the_scenario_block():
    assert "humanoid" in preset_names()
    with pytest.raises(ValueError, match="unknown robot preset 'nao'"):
        load_preset("nao")
    assert load_preset("humanoid") is load_preset("humanoid")  # one record a process
    assert Scenario().robot == RobotConfig(preset="humanoid")
    assert Scenario().robot.load() == humanoid.HUMANOID
    s = load_scenario(PACKAGE / "scenarios" / "a_two_feet_push.yaml")
    assert s.robot.load() == humanoid.HUMANOID
    assert "robot:\n  preset: humanoid" in dump_scenario(s)
    assert load_scenario(None, ["robot.preset=humanoid"]) == load_scenario(None)
    assert hash(humanoid.HUMANOID) == hash(dc.replace(humanoid.HUMANOID))


def test_the_record_plant_is_the_former_plant():
    """`Robot.add_to` parses what the former `add_robot` parsed: same bodies, joints, actuators."""
    from pydrake.multibody.parsing import Parser

    plant = load_preset("humanoid").make_controller_plant()
    former = MultibodyPlant(0.0)
    parser = Parser(former)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    parser.AddModels(url=ROBOT_URL)
    former.Finalize()
    for count in ("num_bodies", "num_joints", "num_actuators", "num_frames", "num_positions"):
        assert getattr(plant, count)() == getattr(former, count)(), count
    ctx, ctx_former = plant.CreateDefaultContext(), former.CreateDefaultContext()
    np.testing.assert_array_equal(plant.CalcMassMatrix(ctx), former.CalcMassMatrix(ctx_former))


URDF = """<?xml version="1.0"?>
<robot name="two_links">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="finger"><inertial><mass value="0.1"/><inertia ixx="0.001" iyy="0.001" izz="0.001"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="finger_joint" type="revolute"><parent link="arm"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/>
    <mimic joint="shoulder" multiplier="1.0" offset="0"/></joint>
</robot>
"""
PACKAGE_FILE = """<?xml version="1.0"?>
<package format="2"><name>two_links_description</name><version>0.0.0</version>
<description>a test model</description><maintainer email="a@b.c">a</maintainer><license>BSD</license>
</package>
"""


def test_the_record_adds_what_a_model_lacks(tmp_path):
    """A URDF robot: the contact frame as a pose on its link, actuators on its joints (it has no
    transmissions), its mimic tag dropped (no coupler constraint on a continuous plant)."""
    (tmp_path / "two_links.urdf").write_text(URDF)
    (tmp_path / "package.xml").write_text(PACKAGE_FILE)
    pose = (0.1, 0.0, -0.2, 0.0, 90.0, 0.0)
    robot = Robot(
        name="two_links", model_url="package://two_links_description/two_links.urdf",
        package_xmls=(str(tmp_path / "package.xml"),), base_body="base",
        contacts={"RH": ContactSpec("RH", "palm", "arm", "RH_contact", "", (0.1, 0.1), "r", pose)},
        posture_seed={}, reaching_arm={}, side_prefixes={"r": "r_"}, mirrored_side="r",
        actuated_joints=("shoulder", "finger_joint"), drop_mimic_tags=True)
    assert robot.model_path() == tmp_path / "two_links.urdf"
    assert robot.link_names() == ("base", "arm", "finger")
    plant = robot.make_controller_plant()
    assert plant.num_actuators() == 2 and plant.num_constraints() == 0
    frame = plant.GetFrameByName("RH_contact")
    assert frame.body().name() == "arm"
    X = frame.GetFixedPoseInBodyFrame()
    expected = RigidTransform(RollPitchYaw(np.radians(pose[3:])), pose[:3])
    assert X.IsNearlyEqualTo(expected, 1e-15)
    with_mimic = MultibodyPlant(1e-3)
    dc.replace(robot, drop_mimic_tags=False).add_to(with_mimic)
    with_mimic.Finalize()
    assert with_mimic.num_constraints() == 1  # Drake's coupler: the tag the record drops


def _imported_names(path: Path) -> list[tuple[str, str]]:
    """(module, name) of every `from ... import name` and `import module` in a file."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            out += [(node.module, a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            out += [(a.name, "") for a in node.names]
    return out


SUBPACKAGES = ("bfc", "baseline", "systems", "loop", "batch", "experiments", "config", "plant", "cli")


@pytest.mark.parametrize("subpackage", SUBPACKAGES)
def test_the_subpackages_import_no_robot_constant(subpackage):
    """The subpackages take the robot of their scenario: none imports `robot.humanoid` (the
    import-linter contract in pyproject.toml says the same) or one of its constants."""
    files = sorted((PACKAGE / subpackage).rglob("*.py"))
    if subpackage == "plant":
        files.append(PACKAGE / "identification.py")
    assert files
    for path in files:
        for module, name in _imported_names(path):
            where = path.relative_to(PACKAGE.parent)
            assert module != "bfc_drake.robot.humanoid", f"{where} imports {module}"
            assert not (module.startswith("bfc_drake.robot") and name in CONSTANTS), f"{where}: {name}"


def test_the_robots_command_lists_each_preset_with_its_mass_joints_and_contacts(capsys):
    """`bfc-drake robots`: every preset of `bfc_drake/robots/`, its mass and joints read from the
    parsed model (the humanoid: 77 kg, 26 actuated joints), its contacts and their faces."""
    import json

    from bfc_drake import cli
    from bfc_drake.robot.presets import preset_names

    assert cli.main(["robots", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [s["preset"] for s in listed] == list(preset_names())
    humanoid = next(s for s in listed if s["preset"] == "humanoid")
    assert humanoid["mass_kg"] == pytest.approx(77.0) and humanoid["actuated_joints"] == 26
    assert [(c["name"], c["size_m"]) for c in humanoid["contacts"]] == [
        ("RF", [0.23, 0.13]), ("LF", [0.23, 0.13]), ("RH", [0.105, 0.135]), ("LH", [0.105, 0.135])]
    assert cli.main(["robots"]) == 0
    text = capsys.readouterr().out
    assert "humanoid: package://bfc_models/humanoid.sdf" in text and "77.0 kg, 26 actuated joints" in text


def test_edited_model_text_drops_what_drake_ignores():
    """A joint's `friction` attribute and the transmissions Drake skips (not simple, or on a
    fixed joint) are removed; the damping and a simple transmission on a moving joint stay;
    and Drake parses the edited text without a warning about them."""
    from bfc_drake.robot.model_text import edited_model_text

    urdf = """<robot name="r">
      <link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>
        <limit effort="10" lower="-1" upper="1" velocity="1"/><dynamics damping="0.5" friction="1.0"/></joint>
      <joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint>
      <transmission name="t1"><type>transmission_interface/SimpleTransmission</type>
        <joint name="j1"/><actuator name="m1"/></transmission>
      <transmission name="t2"><type>transmission_interface/DifferentialTransmission</type>
        <joint name="j1"/><actuator name="m2"/></transmission>
      <transmission name="t3"><type>transmission_interface/SimpleTransmission</type>
        <joint name="j2"/><actuator name="m3"/></transmission>
    </robot>"""
    text = edited_model_text(urdf)
    assert "friction" not in text and 'damping="0.5"' in text
    assert "t1" in text and "t2" not in text and "t3" not in text
    from pydrake.multibody.parsing import Parser

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(text, "urdf")
    plant.Finalize()
    (actuator,) = plant.GetJointActuatorIndices()
    assert plant.get_joint_actuator(actuator).name() == "m1"
