"""`ReplayMarkers` on fixed inputs, through a stand-in Meshcat that records every call."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.analysis import Simulator

from bfc_drake.cli.run import CAMERA_VIEWS
from bfc_drake.robot.humanoid import CONTACTS, HUMANOID, add_robot
from bfc_drake.systems import replay_markers as rm
from bfc_drake.systems.replay_markers import FRICTION_BINS, ReplayMarkers, friction_bin


class FakeMeshcat:
    """Records Meshcat calls: objects by path, and (time, value) per path and property."""

    def __init__(self):
        self.objects = {}
        self.static = {}
        self.frames = {}  # (path, property) -> [(time, value)]

    def Delete(self, path=""):
        self.objects = {p: o for p, o in self.objects.items() if not p.startswith(path)}

    def SetObject(self, path, shape, rgba=None):
        self.objects[path] = (type(shape).__name__, rgba)

    def SetLine(self, path, vertices, line_width=1.0, rgba=None):
        self.objects[path] = ("Line", rgba)

    def SetTransform(self, path, X, time_in_recording=None):
        self._set(path, "transform", RigidTransform(X), time_in_recording)

    def SetProperty(self, path, prop, value, time_in_recording=None):
        self._set(path, prop, value, time_in_recording)

    def _set(self, path, prop, value, t):
        if t is None:
            self.static[(path, prop)] = value
        else:  # as a recording: a value set again at the same time replaces the first
            keys = self.frames.setdefault((path, prop), [])
            if keys and keys[-1][0] == t:
                keys.pop()
            keys.append((t, value))

    def last(self, path, prop):
        return self.frames[(path, prop)][-1]


@pytest.fixture(scope="module")
def plant():
    p = MultibodyPlant(0.0)
    add_robot(p)
    p.Finalize()
    return p


def _markers(plant, meshcat, pushes=("pelvis",)):
    names = ["RF", "LF"]
    supports = {n: RigidTransform([0.0, -0.1 if n == "RF" else 0.1, 0.0]) for n in names}
    return ReplayMarkers(meshcat, plant, HUMANOID.specs(names), supports, {"RF": 0.8, "LF": 0.5},
                         com_reference=[0.02, 0.0, 0.78], push_bodies=pushes)


def _fix(plant, system, context, wrenches, push=None):
    poses = plant.get_body_poses_output_port().Eval(plant.CreateDefaultContext())
    com_state = np.zeros(18)
    com_state[:3] = [0.03, 0.01, 0.77]
    system.GetInputPort("com_state").FixValue(context, com_state)
    system.GetInputPort("wrenches").FixValue(context, np.concatenate(wrenches))
    system.GetInputPort("body_poses").FixValue(context, poses)
    forces = []
    if push is not None:
        F = ExternallyAppliedSpatialForce()
        F.body_index = plant.GetBodyByName("pelvis").index()
        F.p_BoBq_B = np.zeros(3)
        F.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(push, float))
        forces.append(F)
    system.GetInputPort("push_forces").FixValue(context, forces)
    return poses


def test_friction_bins_and_colours():
    assert friction_bin(0.0, 0.8) == 0
    assert friction_bin(0.8, 0.8) == FRICTION_BINS - 1
    assert friction_bin(2.0, 0.8) == FRICTION_BINS - 1
    assert friction_bin(0.4, 0.8) in (FRICTION_BINS // 2 - 1, FRICTION_BINS // 2)
    green, red = rm.friction_colour(0.0), rm.friction_colour(1.0)
    assert green.g() > 0.5 and green.r() == 0.0
    assert red.r() == 1.0 and red.g() == 0.0


def test_camera_views():
    assert CAMERA_VIEWS == rm.CAMERA_VIEWS
    points = [[0.02, 0.0, 0.78], [0.0, -0.1, 0.0], [0.0, 0.1, 0.0]]
    for view in rm.CAMERA_VIEWS:
        camera, target = rm.camera_pose(view, points)
        assert camera[2] == pytest.approx(1.6)  # at the robot's height
        assert 0.5 < target[2] < 1.0 and abs(target[0]) < 0.1
        assert 1.2 < np.linalg.norm((camera - target)[:2]) < 4.0
    camera, target = rm.camera_pose("three_quarter", points)
    d = camera - target
    assert d[0] > 0 and d[1] > 0 and 20 < np.degrees(np.arctan2(d[1], d[0])) < 60
    with pytest.raises(ValueError):
        rm.camera_pose("top", points)


def test_markers_follow_their_inputs(plant):
    mc = FakeMeshcat()
    system = _markers(plant, mc)
    sim = Simulator(system)
    ctx = sim.get_mutable_context()
    # RF: 400 N with friction ratio 0.4 (half of μ = 0.8), CoP at (+2 cm, −1 cm);
    # LF: unloaded.
    f = np.array([160.0, 0.0, 400.0])
    rf = np.concatenate([f, [-0.01 * 400.0, -0.02 * 400.0, 0.0]])
    poses = _fix(plant, system, ctx, [rf, np.zeros(6)], push=[250.0, 0.0, 0.0])
    sim.AdvanceTo(0.1)
    times = [t for t, _ in mc.frames[("replay/com", "transform")]]
    assert np.allclose(np.unique(times), np.arange(4) / 32.0)  # a frame each 1/32 s
    assert mc.last("replay/com", "transform")[1].translation() == pytest.approx([0.03, 0.01, 0.77])

    base = "replay/contacts/RF/wrench"
    k = friction_bin(0.4, 0.8)
    assert mc.last(base, "visible")[1] is True
    assert mc.last(f"{base}/force_{k}", "visible")[1] is True
    for j in range(FRICTION_BINS):  # hidden from the first frame on, but the one in use
        assert mc.frames[(f"{base}/force_{j}", "visible")] == [(0.0, j == k)]
    X_WA = mc.last(base, "transform")[1]
    body = plant.GetBodyByName(CONTACTS["RF"].body)
    X_WC = poses[int(body.index())] @ plant.GetFrameByName(CONTACTS["RF"].frame).GetFixedPoseInBodyFrame()
    assert X_WA.translation() == pytest.approx(X_WC @ np.array([0.02, -0.01, 0.0]), abs=1e-12)
    f_W = X_WC.rotation() @ f
    assert X_WA.rotation().col(2) == pytest.approx(f_W / np.linalg.norm(f_W))
    length = np.linalg.norm(f) / 1000.0
    assert mc.last(f"{base}/force_{k}/head", "position")[1] == pytest.approx([0, 0, length])
    assert mc.frames[("replay/contacts/LF/wrench", "visible")] == [(0.0, False)]

    push = "replay/push/pelvis"
    assert mc.last(push, "visible")[1] is True
    X_WP = mc.last(push, "transform")[1]
    p_pelvis = poses[int(plant.GetBodyByName("pelvis").index())].translation()
    assert X_WP.translation() + [0.5, 0, 0] == pytest.approx(p_pelvis)  # 250 N at 500 N/m
    assert X_WP.rotation().col(2) == pytest.approx([1.0, 0.0, 0.0])

    # The push ends, RF slides to μ: the push arrow hides, RF turns red.
    rf_red = np.concatenate([[400.0, 0.0, 400.0], rf[3:]])
    _fix(plant, system, ctx, [rf_red, rf], push=None)
    sim.AdvanceTo(0.2)
    assert mc.last(push, "visible") == (0.125, False)  # the first frame after the change
    assert mc.last(f"{base}/force_{k}", "visible")[1] is False
    assert mc.last(f"{base}/force_{FRICTION_BINS - 1}", "visible")[1] is True
    assert mc.last("replay/contacts/LF/wrench", "visible")[1] is True


def test_objects_and_overlay(plant):
    mc = FakeMeshcat()
    system = _markers(plant, mc, pushes=())
    ctx = system.CreateDefaultContext()
    _fix(plant, system, ctx, [np.zeros(6), np.zeros(6)])
    simulator = Simulator(system, ctx)
    simulator.Initialize()
    for path in ("replay/com/sphere", "replay/com_ground", "replay/com_reference/sphere",
                 "replay/contacts/RF/support/x+", "replay/contacts/LF/wrench/cop",
                 f"replay/contacts/LF/wrench/force_{FRICTION_BINS - 1}/head"):
        assert path in mc.objects, path
        assert mc.static[(f"{path}/<object>", "material.depthTest")] is False
    assert not any(p.startswith("replay/push") for p in mc.objects)
    # The reference CoM is fainter than the estimate.
    assert mc.objects["replay/com_reference/sphere"][1].a() < mc.objects["replay/com/sphere"][1].a()
    X = mc.static[("replay/contacts/LF/support", "transform")]
    assert X.translation() == pytest.approx([0.0, 0.1, 0.001])
    hx = CONTACTS["LF"].half_size[0]
    assert mc.static[("replay/contacts/LF/support/x+", "transform")].translation()[0] == hx
    assert RotationMatrix(X.rotation()).IsExactlyIdentity()


def test_a_moving_reference_draws_its_path_and_the_sphere_follows_it(plant):
    """Issue 19: with a motion the replay shows the reference CoM's path and where it is."""
    mc = FakeMeshcat()
    names = ["RF", "LF"]
    supports = {n: RigidTransform([0.0, -0.1 if n == "RF" else 0.1, 0.0]) for n in names}
    path = np.stack([np.array([0.02, y, 0.78]) for y in np.linspace(0.0, 0.08, 9)])
    system = ReplayMarkers(mc, plant, HUMANOID.specs(names), supports, {"RF": 0.8, "LF": 0.5},
                           com_reference=path[0], push_bodies=(), reference_path=path)
    sim = Simulator(system)
    ctx = sim.get_mutable_context()
    _fix(plant, system, ctx, [np.zeros(6), np.zeros(6)])
    system.GetInputPort("reference_com").FixValue(ctx, [0.02, 0.05, 0.78])
    sim.AdvanceTo(0.1)
    assert mc.objects["replay/com_reference/path"][0] == "Line"
    assert mc.objects["replay/com_reference/ground_path"][0] == "Line"
    assert mc.last("replay/com_reference/sphere", "transform")[1].translation() == pytest.approx(
        [0.02, 0.05, 0.78])
    assert mc.last("replay/com_reference/ground", "transform")[1].translation()[:2] == pytest.approx(
        [0.02, 0.05])
    # Without a path, the reference is static: no input, no frames.
    static = _markers(plant, FakeMeshcat())
    assert not static.HasInputPort("reference_com")


def test_contact_events_show_which_contacts_the_model_holds(plant):
    """Issue 19 §2: a contact out of the reduced model has a grey outline instead of the blue one."""
    mc = FakeMeshcat()
    names = ["RF", "LF"]
    supports = {n: RigidTransform([0.0, -0.1 if n == "RF" else 0.1, 0.0]) for n in names}
    path = np.stack([np.array([0.02, 0.0, 0.78])] * 2)
    system = ReplayMarkers(mc, plant, HUMANOID.specs(names), supports, {"RF": 0.8, "LF": 0.5},
                           com_reference=path[0], push_bodies=(), reference_path=path, contact_events=True)
    sim = Simulator(system)
    ctx = sim.get_mutable_context()
    _fix(plant, system, ctx, [np.zeros(6), np.zeros(6)])
    system.GetInputPort("reference_com").FixValue(ctx, path[0])
    system.GetInputPort("active_contacts").FixValue(ctx, [1.0, 1.0])
    sim.AdvanceTo(0.1)
    assert mc.objects["replay/contacts/RF/support_out/x+"][0] == "Box"
    assert mc.last("replay/contacts/RF/support_out", "visible")[1] is False
    system.GetInputPort("active_contacts").FixValue(ctx, [0.0, 1.0])  # the right foot lifted
    sim.AdvanceTo(0.2)
    t, shown = mc.last("replay/contacts/RF/support_out", "visible")
    assert shown is True and t > 0.1
    assert mc.last("replay/contacts/RF/support", "visible")[1] is False
    assert mc.last("replay/contacts/LF/support", "visible")[1] is True
