"""Checks of the robot and environment model files in models/."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import (
    Box,
    Capsule,
    ReadObjToTriangleSurfaceMesh,
    Role,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
PACKAGE_XML = MODELS / "package.xml"
ROBOT_URL = "package://bfc_models/humanoid.sdf"

CONTACT_FRAMES = {
    "RF_contact": "r_sole",
    "LF_contact": "l_sole",
    "RH_contact": "r_palm",
    "LH_contact": "l_palm",
}
SENSOR_WELDS = {
    "r_ankle_ft": ("r_ankle_roll_link", "r_sole"),
    "l_ankle_ft": ("l_ankle_roll_link", "l_sole"),
    "r_wrist_ft": ("r_wrist_roll_link", "r_palm"),
    "l_wrist_ft": ("l_wrist_roll_link", "l_palm"),
}
PATCHES = {  # file -> (area m^2, size x, size y, number of triangles)
    "patch_2cm_1x1.obj": (0.0004, 0.02, 0.02, 2),
    "patch_2cm_2x1.obj": (0.0004, 0.02, 0.02, 2 * 2),
    "patch_2cm_2x2.obj": (0.0004, 0.02, 0.02, 2 * 2 * 2),
    "sole_flat_8x4.obj": (0.0299, 0.23, 0.13, 2 * 8 * 4),
    "palm_flat_4x4.obj": (0.014175, 0.105, 0.135, 2 * 4 * 4),
}
HALF_SITTING = {"hip_pitch": -0.35, "knee": 0.70, "ankle_pitch": -0.35}


def make_parser(plant):
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    return parser


@pytest.fixture(scope="module")
def robot():
    plant = MultibodyPlant(time_step=1e-3)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    (model,) = make_parser(plant).AddModels(url=ROBOT_URL)
    plant.Finalize()
    return plant, scene_graph, model


def robot_bodies(plant, model):
    return [plant.get_body(i) for i in plant.GetBodyIndices(model)]


def revolute_joints(plant, model):
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(model)]
    return [j for j in joints if j.type_name() == "revolute"]


def test_actuators(robot):
    plant, _, model = robot
    assert plant.num_actuators() == 26
    assert len(revolute_joints(plant, model)) == 26
    actuated = {plant.get_joint_actuator(i).joint().name()
                for i in plant.GetJointActuatorIndices(model)}
    assert actuated == {j.name() for j in revolute_joints(plant, model)}
    # Floating base + 26 joints.
    assert plant.num_positions() == 7 + 26
    assert plant.num_velocities() == 6 + 26
    assert plant.GetBodyByName("pelvis").is_floating_base_body()


def test_total_mass(robot):
    plant, _, model = robot
    context = plant.CreateDefaultContext()
    mass = plant.CalcTotalMass(context, [model])
    assert mass == pytest.approx(77.0, abs=0.5)
    assert sum(b.default_mass() for b in robot_bodies(plant, model)) == pytest.approx(77.0)


def test_joint_limits(robot):
    plant, _, model = robot
    efforts = {"hip": 300, "knee": 300, "ankle": 200, "shoulder": 150,
               "elbow": 100, "wrist": 60}
    for joint in revolute_joints(plant, model):
        for limits in (joint.position_lower_limits(), joint.position_upper_limits(),
                       joint.velocity_lower_limits(), joint.velocity_upper_limits()):
            assert np.all(np.isfinite(limits)), joint.name()
        assert joint.position_lower_limits()[0] < 0.0 < joint.position_upper_limits()[0]
        assert joint.velocity_upper_limits()[0] > 0.0
        assert joint.default_damping() == 0.0, joint.name()
        actuator = plant.GetJointActuatorByName(joint.name())
        assert np.isfinite(actuator.effort_limit()) and actuator.effort_limit() > 0
        group = joint.name().split("_")[1]
        assert actuator.effort_limit() == efforts[group], joint.name()
    # The elbow bends the forearm forward for q < 0 (documented convention).
    elbow = plant.GetJointByName("r_elbow")
    assert elbow.position_lower_limits()[0] == pytest.approx(-2.5)
    assert elbow.position_upper_limits()[0] == pytest.approx(0.05)
    context = plant.CreateDefaultContext()
    elbow.set_angle(context, -1.0)
    p_palm = plant.GetFrameByName("RH_contact").CalcPoseInWorld(context).translation()
    p_elbow = plant.GetBodyByName("r_forearm").EvalPoseInWorld(context).translation()
    assert p_palm[0] > p_elbow[0] + 0.2


def test_contact_frames_and_welds(robot):
    plant, _, _ = robot
    for frame, body in CONTACT_FRAMES.items():
        f = plant.GetFrameByName(frame)
        assert f.body().name() == body
        assert f.GetFixedPoseInBodyFrame().IsExactlyIdentity()
    for name, (parent, child) in SENSOR_WELDS.items():
        joint = plant.GetJointByName(name)
        assert joint.type_name() == "weld"
        assert joint.parent_body().name() == parent
        assert joint.child_body().name() == child
        # The reaction wrench is reported at the joint's child frame: it must
        # be the contact-surface centre.
        assert joint.frame_on_child().GetFixedPoseInBodyFrame().IsExactlyIdentity()


def test_zero_configuration_kinematics(robot):
    plant, _, _ = robot
    context = plant.CreateDefaultContext()
    assert plant.GetFreeBodyPose(context, plant.GetBodyByName("pelvis")).IsExactlyIdentity()
    leg = -0.05 - 0.36 - 0.36 - 0.08
    expected = {
        "RF_contact": [0.02, -0.1, leg],
        "LF_contact": [0.02, 0.1, leg],
        # Torso origin 0.1 above the pelvis, shoulders 0.30 above the torso.
        "RH_contact": [0.0, -0.2, 0.1 + 0.30 - 0.28 - 0.25 - 0.10],
        "LH_contact": [0.0, 0.2, 0.1 + 0.30 - 0.28 - 0.25 - 0.10],
    }
    for name, p in expected.items():
        X = plant.GetFrameByName(name).CalcPoseInWorld(context)
        np.testing.assert_allclose(X.translation(), p, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(X.rotation().matrix(), np.eye(3), atol=1e-12)
    # A few intermediate joints, to catch links left at the model origin.
    for body, p in {"r_shank": [0, -0.1, -0.41], "l_ankle_roll_link": [0, 0.1, -0.77],
                    "torso": [0, 0, 0.1], "head": [0, 0, 0.52],
                    "l_forearm": [0, 0.2, 0.12], "r_wrist_roll_link": [0, -0.2, -0.13]
                    }.items():
        X = plant.GetBodyByName(body).EvalPoseInWorld(context)
        np.testing.assert_allclose(X.translation(), p, atol=1e-12, err_msg=body)


def test_spatial_inertias(robot):
    plant, _, model = robot
    for body in robot_bodies(plant, model):
        M = body.default_spatial_inertia()
        assert M.get_mass() > 0.0, body.name()
        assert M.IsPhysicallyValid(), body.name()
        I_Bcm = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        assert np.all(np.linalg.eigvalsh(I_Bcm) > 0.0), body.name()


def _lowest_z(shape, X_WG):
    """Lowest world z of a Box, Capsule or Sphere at pose X_WG."""
    p, R = X_WG.translation(), X_WG.rotation().matrix()
    if isinstance(shape, Sphere):
        return p[2] - shape.radius()
    if isinstance(shape, Capsule):
        return p[2] - abs(R[2, 2]) * shape.length() / 2 - shape.radius()
    if isinstance(shape, Box):
        half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        return p[2] - np.abs(R[2, :]) @ half
    raise AssertionError(f"unexpected collision shape {shape}")


def test_collision_geometry(robot):
    plant, scene_graph, model = robot
    inspector = scene_graph.model_inspector()
    context = plant.CreateDefaultContext()
    sole_z = plant.GetFrameByName("RF_contact").CalcPoseInWorld(context).translation()[2]
    palm_z = plant.GetFrameByName("RH_contact").CalcPoseInWorld(context).translation()[2]
    with_collision = set()
    for body in robot_bodies(plant, model):
        for gid in plant.GetCollisionGeometriesForBody(body):
            with_collision.add(body.name())
            assert inspector.GetName(gid) == f"humanoid::{body.name()}_collision"
            props = inspector.GetProximityProperties(gid)
            assert not props.HasGroup("hydroelastic"), body.name()
            X_WG = body.EvalPoseInWorld(context) @ inspector.GetPoseInFrame(gid)
            z = _lowest_z(inspector.GetShape(gid), X_WG)
            if body.name().endswith(("thigh", "shank")):
                assert z >= sole_z + 0.10 - 1e-12, body.name()
            if body.name().endswith(("forearm", "wrist_roll_link")):
                assert z >= palm_z + 0.05 - 1e-12, body.name()
    expected = {"pelvis", "torso", "head"} | {
        f"{s}_{n}" for s in "rl"
        for n in ("thigh", "shank", "upper_arm", "forearm", "wrist_roll_link")}
    assert with_collision == expected
    # Every major link is visible.
    for body in robot_bodies(plant, model):
        frame_id = plant.GetBodyFrameIdOrThrow(body.index())
        assert inspector.NumGeometriesForFrameWithRole(frame_id, Role.kIllustration) > 0, \
            body.name()


def test_half_sitting_com(robot):
    plant, _, model = robot
    context = plant.CreateDefaultContext()
    for s in "rl":
        for joint, q in HALF_SITTING.items():
            plant.GetJointByName(f"{s}_{joint}").set_angle(context, q)
    pelvis = plant.GetBodyByName("pelvis")
    X_WF = plant.GetFrameByName("RF_contact").CalcPoseInWorld(context)
    np.testing.assert_allclose(X_WF.rotation().matrix(), np.eye(3), atol=1e-12)  # flat
    plant.SetFreeBodyPose(context, pelvis, RigidTransform([0, 0, -X_WF.translation()[2]]))
    for frame in ("RF_contact", "LF_contact"):
        z = plant.GetFrameByName(frame).CalcPoseInWorld(context).translation()[2]
        assert z == pytest.approx(0.0, abs=1e-12)
    com = plant.CalcCenterOfMassPositionInWorld(context, [model])
    pelvis_z = plant.GetFreeBodyPose(context, pelvis).translation()[2]
    print(f"\nhalf-sitting: pelvis height {pelvis_z:.4f} m, "
          f"CoM {np.array2string(com, precision=4)} m (height {com[2]:.4f} m)")
    assert 0.7 < com[2] < 0.9
    # The CoM is over the support polygon (between the feet, within the soles).
    assert abs(com[1]) < 1e-9
    assert abs(com[0] - X_WF.translation()[0]) < 0.23 / 2


@pytest.mark.parametrize("name", sorted(PATCHES))
def test_patch_meshes(name):
    area, lx, ly, ntri = PATCHES[name]
    mesh = ReadObjToTriangleSurfaceMesh(str(MODELS / "meshes" / name))
    assert mesh.num_triangles() == ntri
    assert mesh.total_area() == pytest.approx(area, rel=1e-9)
    V = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())])
    np.testing.assert_allclose(V[:, 2], 0.0, atol=0.0)
    np.testing.assert_allclose(V.min(axis=0)[:2], [-lx / 2, -ly / 2], atol=1e-12)
    np.testing.assert_allclose(V.max(axis=0)[:2], [lx / 2, ly / 2], atol=1e-12)
    for i in range(mesh.num_triangles()):
        np.testing.assert_allclose(mesh.face_normal(i), [0, 0, -1], atol=1e-12)
        # Square-ish cells: equal-area triangles.
        assert mesh.area(i) == pytest.approx(area / ntri, rel=1e-9)
    # Open surface: every boundary edge is used by one triangle only.
    edges = {}
    for t in mesh.triangles():
        v = [t.vertex(k) for k in range(3)]
        for a, b in ((v[0], v[1]), (v[1], v[2]), (v[2], v[0])):
            edges[frozenset((a, b))] = edges.get(frozenset((a, b)), 0) + 1
    assert min(edges.values()) == 1 and max(edges.values()) == 2


CORNER_MESHES = {  # file -> (face size x, y, cells per patch): four 2 cm patches on the corners
    "sole_corners_1x1.obj": (0.23, 0.13, 1),
    "palm_corners_1x1.obj": (0.105, 0.135, 1),
    "sole_corners_2x2.obj": (0.23, 0.13, 2),
    "palm_corners_2x2.obj": (0.105, 0.135, 2),
}


@pytest.mark.parametrize("name", sorted(CORNER_MESHES))
def test_corner_meshes_hold_the_four_patches(name):
    """One mesh per face = the four corner patches, triangle for triangle."""
    fx, fy, cells = CORNER_MESHES[name]
    mesh = ReadObjToTriangleSurfaceMesh(str(MODELS / "meshes" / name))
    patch = ReadObjToTriangleSurfaceMesh(str(MODELS / "meshes" / f"patch_2cm_{cells}x{cells}.obj"))
    assert mesh.num_triangles() == 4 * patch.num_triangles()
    assert mesh.total_area() == pytest.approx(4 * 0.0004, rel=1e-9)
    cent = np.array([mesh.element_centroid(i) for i in range(mesh.num_triangles())])
    pc = np.array([patch.element_centroid(i) for i in range(patch.num_triangles())])
    expected = np.concatenate([pc + [sx * fx / 2, sy * fy / 2, 0] for sx in (1, -1) for sy in (1, -1)])
    np.testing.assert_allclose(cent, expected, atol=1e-12)
    for i in range(mesh.num_triangles()):
        np.testing.assert_allclose(mesh.face_normal(i), [0, 0, -1], atol=1e-12)
        assert mesh.area(i) == pytest.approx(patch.area(0), rel=1e-9)


ENVIRONMENT = {  # model -> (collision geometry whose top is the surface, size)
    "floor": ("floor_collision", (6.0, 6.0, 0.1)),
    "table": ("top_collision", (0.6, 1.2, 0.04)),
    "panel": ("panel_collision", (0.6, 0.6, 0.03)),
}


@pytest.mark.parametrize("name", sorted(ENVIRONMENT))
def test_environment_parses(name):
    geom, size = ENVIRONMENT[name]
    plant = MultibodyPlant(time_step=1e-3)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    (model,) = make_parser(plant).AddModels(
        url=f"package://bfc_models/environment/{name}.sdf")
    assert plant.GetModelInstanceName(model) == name
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    body = plant.GetBodyByName(name, model)
    assert plant.IsAnchored(body)
    frame_id = plant.GetBodyFrameIdOrThrow(body.index())
    gid = inspector.GetGeometryIdByName(frame_id, Role.kProximity, f"{name}::{geom}")
    shape = inspector.GetShape(gid)
    np.testing.assert_allclose([shape.width(), shape.depth(), shape.height()], size)
    # The top of the support box is the model frame's xy plane, normal +z.
    X_BG = inspector.GetPoseInFrame(gid)
    np.testing.assert_allclose(X_BG.translation(), [0, 0, -size[2] / 2], atol=1e-12)
    assert X_BG.rotation().IsExactlyIdentity()
    assert inspector.NumGeometriesForFrameWithRole(frame_id, Role.kIllustration) > 0


def test_environment_placed_by_pose():
    """Static models are welded at parse time; an <include> with a pose places them."""
    plant = MultibodyPlant(time_step=1e-3)
    wrapper = """<?xml version="1.0"?>
<sdf version="1.9"><model name="scene">
  <include><uri>package://bfc_models/environment/panel.sdf</uri><name>wall</name>
    <pose>0.5 0 1.0 0 -1.5707963267948966 0</pose></include>
  <include><uri>package://bfc_models/environment/table.sdf</uri>
    <pose>0.6 0 0.75 0 0 0</pose></include>
</model></sdf>"""
    make_parser(plant).AddModelsFromString(wrapper, "sdf")
    plant.Finalize()
    context = plant.CreateDefaultContext()
    X_WP = plant.GetBodyByName("panel").EvalPoseInWorld(context)
    np.testing.assert_allclose(X_WP.translation(), [0.5, 0, 1.0], atol=1e-12)
    # A vertical panel facing -x (towards a robot standing at the origin).
    np.testing.assert_allclose(X_WP.rotation().matrix()[:, 2], [-1, 0, 0], atol=1e-12)
    X_WT = plant.GetBodyByName("table").EvalPoseInWorld(context)
    np.testing.assert_allclose(X_WT.translation(), [0.6, 0, 0.75], atol=1e-12)


def test_generated_files_are_committed():
    """models/tools/make_model.py reproduces the committed files exactly."""
    spec = importlib.util.spec_from_file_location(
        "make_model", MODELS / "tools" / "make_model.py")
    make_model = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_model)
    for rel, text in make_model.generated_files().items():
        assert (MODELS / rel).read_text() == text, f"{rel} is stale: re-run make_model.py"
