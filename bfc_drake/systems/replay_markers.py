"""`ReplayMarkers`: what the balance controller works with, drawn in Meshcat.

Published at the recording rate, so that every marker lands in the frames of a
`Meshcat.StaticHtml()` recording (a Meshcat animation holds transforms and
properties only: every object is created once, at initialization, and then only
moved, scaled or shown/hidden):

- the estimated CoM (a sphere, a plumb line and its ground projection) and the
  reference CoM, fainter;
- per contact: the support region (the sole or palm rectangle) outlined on its
  support, the measured CoP (a dot) and the measured contact force (an arrow from
  the CoP along the force), coloured by its friction ratio ‖f_t‖/f_n over μ in
  `FRICTION_BINS` steps from green (0) to red (at μ or beyond). The colour is a
  choice between that many arrows, one visible at a time: Meshcat's `color`
  property is not animatable, and the animatable `material.color` would break a
  live viewer (Meshcat sets it as a plain array there);
- per pushed body: an arrow ending at the body's origin, along the push, visible
  while it acts;
- with contact events (input `active_contacts`), which contacts the reduced model holds:
  a contact's support outline is blue while it is in the model and grey while it is out
  (removed, lifted, switching).

Markers are drawn on top of the robot (no depth test), since the CoM and the
arrows sit inside its links. `camera_pose` gives a camera that frames the robot.
"""

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatCone, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from bfc_drake.robot.record import ContactSpec

RECORDING_FPS = 32.0  # frames per second of the recordings (`simulate.run`)
FRICTION_BINS = 10  # colour steps of a force arrow between friction ratio 0 and μ
PREFIX = "replay"  # the markers' Meshcat path, /drake/replay
CAMERA_VIEWS = ("three_quarter", "side", "front")
FORCE_RADIUS = 0.01  # m, contact force arrows
PUSH_RADIUS = 0.015  # m, push arrows

COM_RGBA = Rgba(1.0, 0.85, 0.0, 1.0)
COM_REFERENCE_RGBA = Rgba(1.0, 0.85, 0.0, 0.3)
SUPPORT_RGBA = Rgba(0.0, 0.55, 1.0, 1.0)
SUPPORT_OUT_RGBA = Rgba(0.55, 0.55, 0.55, 1.0)  # a contact out of the reduced model
COP_RGBA = Rgba(0.85, 0.0, 0.85, 1.0)
PUSH_RGBA = Rgba(0.35, 0.2, 1.0, 1.0)


def friction_colour(s: float) -> Rgba:
    """Green at s = 0, yellow at 0.5, red at s >= 1 (s = friction ratio / μ)."""
    s = float(np.clip(s, 0.0, 1.0))
    return Rgba(min(1.0, 2.0 * s), min(1.0, 2.0 * (1.0 - s)) * 0.8, 0.0, 1.0)


def friction_bin(ratio: float, mu: float) -> int:
    """The colour step of a friction ratio: 0 .. FRICTION_BINS - 1 (the last: at μ or beyond)."""
    s = ratio / mu if mu > 0 else 1.0
    return int(np.clip(np.floor(s * (FRICTION_BINS - 1) + 0.5), 0, FRICTION_BINS - 1))


def camera_pose(view: str, points, height: float = 1.6):
    """(camera position, target) in the world for a view of the robot among `points`.

    `points` are world positions the frame must hold (the CoM, the contacts); the
    robot faces +x. The camera is at the robot's height, looking at its middle.
    `three_quarter`: from the front left, 35° off the front; `side`: from its left
    (+y); `front`: from ahead (+x).
    """
    if view not in CAMERA_VIEWS:
        raise ValueError(f"unknown camera view '{view}' (one of {', '.join(CAMERA_VIEWS)})")
    p = np.atleast_2d(np.asarray(points, float))
    lo, hi = p.min(axis=0), p.max(axis=0)
    centre = 0.5 * (lo + hi)
    target = np.array([centre[0], centre[1], 0.45 * height])
    # The vertical field of view is 75°: 1.3 × the robot's height fits at this distance.
    extent = max(height, float(np.linalg.norm(hi[:2] - lo[:2])) + 0.6)
    distance = 0.55 * 1.3 * extent / np.tan(np.radians(37.5))
    azimuth = {"three_quarter": np.radians(35.0), "side": np.radians(90.0), "front": 0.0}[view]
    direction = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
    camera = target + distance * direction + np.array([0.0, 0.0, height - target[2]])
    return camera, target


def _overlay(meshcat: Meshcat, path: str) -> None:
    """Draw the object at `path` over everything else (its links hide it otherwise)."""
    meshcat.SetProperty(f"{path}/<object>", "material.depthTest", False)
    meshcat.SetProperty(f"{path}/<object>", "renderOrder", 10.0)


class ReplayMarkers(LeafSystem):
    """Publishes the CoM, CoP, support, contact-force and push markers to Meshcat.

    Inputs: `com_state` (the estimator's, CoM position first), `wrenches` (per
    contact (f, τ) at the contact frame, in it: the measured wrenches),
    `body_poses` (the plant's) and `push_forces` (the push generator's spatial
    forces). It has no outputs; it publishes at `publish_period` and at
    initialization.

    It keeps no run in itself: `_shown` and `_bin` mirror what its Meshcat shows (which
    markers are visible, which force colour is up), so that a property is sent only when
    it changes. They follow the Meshcat, which every context publishes to alike, not a
    Context (as Drake's `MeshcatVisualizer` keeps what it has sent), and the
    initialization publish clears the Meshcat's markers and them together.
    """

    def __init__(self, meshcat: Meshcat, plant, contacts: Sequence[ContactSpec], supports: dict,
                 friction: dict, com_reference, push_bodies=(), publish_period: float = 1.0 / RECORDING_FPS,
                 newtons_per_meter: float = 1000.0, push_newtons_per_meter: float = 500.0,
                 prefix: str = PREFIX, reference_path=None, contact_events: bool = False):
        """`contacts`: the robot's `ContactSpec`s of the contacts, in order (their frames, kinds
        and faces). `reference_path`: a moving CoM reference's points (k, 3), world: drawn as a line
        with its ground projection, and the reference sphere then follows the input
        `reference_com` (3); None: the static `com_reference`. `contact_events`: an input
        `active_contacts` (n, the reference's) shows which contacts are in the model."""
        super().__init__()
        self._meshcat = meshcat
        self._specs = {c.name: c for c in contacts}
        self._names = list(self._specs)
        self._supports = {n: RigidTransform(supports[n]) for n in self._names}
        self._mu = {n: float(friction[n]) for n in self._names}
        self._com_ref = np.asarray(com_reference, float)
        self._k = float(newtons_per_meter)
        self._k_push = float(push_newtons_per_meter)
        self._prefix = prefix
        ctx = plant.CreateDefaultContext()
        self._contact_body = []
        for n in self._names:
            frame = plant.GetFrameByName(self._specs[n].frame)
            X_BC = frame.CalcPose(ctx, frame.body().body_frame())
            self._contact_body.append((int(frame.body().index()), X_BC))
        bodies = list(dict.fromkeys(push_bodies))
        self._push_bodies = {int(plant.GetBodyByName(b).index()): b for b in bodies}
        soles = [self._supports[n].translation()[2] for n in self._names if self._specs[n].kind == "sole"]
        self._ground_z = min(soles) if soles else 0.0
        self._shown: dict[str, bool] = {}
        self._bin: dict[str, int] = {}

        self._ref_path = None if reference_path is None else np.asarray(reference_path, float).reshape(-1, 3)
        self._ref_in = None if reference_path is None else self.DeclareVectorInputPort("reference_com", 3)
        self._active_in = (self.DeclareVectorInputPort("active_contacts", len(self._names)) if contact_events
                           else None)
        self._com_in = self.DeclareVectorInputPort("com_state", 18)
        self._wrench_in = self.DeclareVectorInputPort("wrenches", 6 * len(self._names))
        self._poses_in = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._push_in = self.DeclareAbstractInputPort(
            "push_forces", AbstractValue.Make([ExternallyAppliedSpatialForce()]))
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)

    # Paths, under /drake/<prefix>.
    def path(self, *parts: str) -> str:
        return "/".join([self._prefix, *parts])

    def _initialize(self, context):
        m = self._meshcat
        m.Delete(self._prefix)
        self._shown.clear()
        self._bin.clear()
        # The CoM: a sphere with a plumb line to its ground projection.
        m.SetObject(self.path("com", "sphere"), Sphere(0.03), COM_RGBA)
        _overlay(m, self.path("com", "sphere"))
        m.SetLine(self.path("com", "plumb"), np.array([[0.0, 0.0], [0.0, 0.0], [0.0, -1.0]]), 2.0, COM_RGBA)
        m.SetObject(self.path("com_ground"), Cylinder(0.03, 0.002), COM_RGBA)
        _overlay(m, self.path("com_ground"))
        # The reference CoM, fainter, and its projection.
        m.SetObject(self.path("com_reference", "sphere"), Sphere(0.05), COM_REFERENCE_RGBA)
        _overlay(m, self.path("com_reference", "sphere"))
        m.SetTransform(self.path("com_reference", "sphere"), RigidTransform(self._com_ref))
        m.SetObject(self.path("com_reference", "ground"), Cylinder(0.05, 0.001), COM_REFERENCE_RGBA)
        _overlay(m, self.path("com_reference", "ground"))
        m.SetTransform(self.path("com_reference", "ground"),
                       RigidTransform([self._com_ref[0], self._com_ref[1], self._ground_z + 0.001]))
        if self._ref_path is not None:
            # The moving reference's whole path, and its ground projection.
            m.SetLine(self.path("com_reference", "path"), self._ref_path.T.copy(), 2.0, COM_REFERENCE_RGBA)
            ground = self._ref_path.copy()
            ground[:, 2] = self._ground_z + 0.002
            m.SetLine(self.path("com_reference", "ground_path"), ground.T.copy(), 2.0, COM_REFERENCE_RGBA)
        for n in self._names:
            self._add_support(n)
            self._add_contact(n)
            if self._active_in is not None:
                self._add_support(n, "support_out", SUPPORT_OUT_RGBA)
                self._shown[self.path("contacts", n, "support_out")] = False
                self._shown[self.path("contacts", n, "support")] = True
        for name in self._push_bodies.values():
            self._add_arrow(self.path("push", name), PUSH_RADIUS, PUSH_RGBA)
            self._shown[self.path("push", name)] = False
        # Everything that may be hidden starts hidden, in the first frame too: before
        # its first key an animated property takes that key's value.
        for path, shown in self._shown.items():
            m.SetProperty(path, "visible", shown)
            m.SetProperty(path, "visible", shown, context.get_time())
        self._publish(context)

    def _add_support(self, name, key: str = "support", rgba: Rgba = SUPPORT_RGBA):
        """The sole or palm rectangle as four thin bars, 1 mm above the support."""
        hx, hy = self._specs[name].half_size
        w, h = 0.006, 0.002
        bars = {"x+": ([hx, 0, 0], [w, 2 * hy + w, h]), "x-": ([-hx, 0, 0], [w, 2 * hy + w, h]),
                "y+": ([0, hy, 0], [2 * hx + w, w, h]), "y-": ([0, -hy, 0], [2 * hx + w, w, h])}
        base = self.path("contacts", name, key)
        self._meshcat.SetTransform(base, self._supports[name] @ RigidTransform([0, 0, 0.001]))
        for side, (offset, size) in bars.items():
            p = f"{base}/{side}"
            self._meshcat.SetObject(p, Box(*size), rgba)
            self._meshcat.SetTransform(p, RigidTransform(offset))
            _overlay(self._meshcat, p)

    def _add_contact(self, name):
        """The CoP dot and one force arrow per colour step, all hidden."""
        base = self.path("contacts", name, "wrench")
        m = self._meshcat
        m.SetObject(f"{base}/cop", Sphere(0.015), COP_RGBA)
        _overlay(m, f"{base}/cop")
        for k in range(FRICTION_BINS):
            arrow = f"{base}/force_{k}"
            self._add_arrow(arrow, FORCE_RADIUS, friction_colour(k / (FRICTION_BINS - 1)))
            self._shown[arrow] = False
        self._shown[base] = False

    def _add_arrow(self, path, radius, rgba):
        """An arrow along +z from the origin: a shaft and a head, set by `_set_arrow`."""
        m = self._meshcat
        m.SetObject(f"{path}/shaft", Cylinder(radius, 1.0), rgba)
        m.SetObject(f"{path}/head", MeshcatCone(4 * radius, 2 * radius, 2 * radius), rgba)
        m.SetTransform(f"{path}/head", RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0, 0, 0]))
        _overlay(m, f"{path}/shaft")
        _overlay(m, f"{path}/head")

    def _set_arrow(self, path, length, radius, t):
        """The arrow at `path` ends `length` along +z (its head 4 radii long)."""
        head = 4 * radius
        shaft = max(length - head, 1e-4)
        self._meshcat.SetProperty(f"{path}/shaft", "scale", [1.0, 1.0, shaft], t)
        self._meshcat.SetProperty(f"{path}/shaft", "position", [0.0, 0.0, 0.5 * shaft], t)
        self._meshcat.SetProperty(f"{path}/head", "position", [0.0, 0.0, max(length, head)], t)

    def _show(self, path, visible, t):
        if self._shown.get(path) != visible:
            self._meshcat.SetProperty(path, "visible", visible, t)
            self._shown[path] = visible

    def _publish(self, context):
        m = self._meshcat
        t = context.get_time()
        com = np.asarray(self._com_in.Eval(context))[:3]
        m.SetTransform(self.path("com"), RigidTransform(com), t)
        m.SetProperty(self.path("com", "plumb"), "scale", [1.0, 1.0, max(com[2] - self._ground_z, 1e-3)], t)
        m.SetProperty(self.path("com_ground"), "position", [com[0], com[1], self._ground_z + 0.001], t)
        if self._ref_in is not None:
            ref = np.asarray(self._ref_in.Eval(context))
            m.SetTransform(self.path("com_reference", "sphere"), RigidTransform(ref), t)
            m.SetTransform(self.path("com_reference", "ground"),
                           RigidTransform([ref[0], ref[1], self._ground_z + 0.001]), t)
        poses = self._poses_in.Eval(context)
        wrenches = np.asarray(self._wrench_in.Eval(context)).reshape(-1, 6)
        for k, n in enumerate(self._names):
            self._publish_contact(n, poses, wrenches[k], self._contact_body[k], t)
        if self._active_in is not None:
            active = np.asarray(self._active_in.Eval(context)) >= 1.0 - 1e-9
            for k, n in enumerate(self._names):
                self._show(self.path("contacts", n, "support"), bool(active[k]), t)
                self._show(self.path("contacts", n, "support_out"), not active[k], t)
        if self._push_bodies:
            self._publish_pushes(poses, self._push_in.Eval(context), t)

    def _publish_contact(self, name, poses, wrench, body, t):
        base = self.path("contacts", name, "wrench")
        f, tau = wrench[:3], wrench[3:]
        loaded = bool(len(poses)) and bool(f[2] > 1.0)  # N: unloaded or before the first step
        self._show(base, loaded, t)
        if not loaded:
            return
        body_index, X_BC = body
        X_WC = poses[body_index] @ X_BC
        cop_C = np.array([-tau[1] / f[2], tau[0] / f[2], 0.0])  # as metrics.collect_log
        f_W = X_WC.rotation() @ f
        X_WA = RigidTransform(RotationMatrix.MakeFromOneVector(f_W, 2), X_WC @ cop_C)
        self._meshcat.SetTransform(base, X_WA, t)
        k = friction_bin(float(np.hypot(f[0], f[1]) / f[2]), self._mu[name])
        arrow = f"{base}/force_{k}"
        previous = self._bin.get(name)
        if previous is not None and previous != k:
            self._show(f"{base}/force_{previous}", False, t)
        self._show(arrow, True, t)
        self._bin[name] = k
        self._set_arrow(arrow, float(np.linalg.norm(f_W)) / self._k, FORCE_RADIUS, t)

    def _publish_pushes(self, poses, forces, t):
        """Each pushed body's arrow ends at its origin, along the total push on it."""
        total = {b: np.zeros(3) for b in self._push_bodies}
        for F in forces:
            b = int(F.body_index)
            if b in total:
                total[b] += F.F_Bq_W.translational()
        for b, name in self._push_bodies.items():
            path = self.path("push", name)
            f = total[b]
            norm = float(np.linalg.norm(f))
            acting = norm > 1e-9 and bool(len(poses))
            self._show(path, acting, t)
            if not acting:
                continue
            length = norm / self._k_push
            p_W = poses[b].translation()
            R = RotationMatrix.MakeFromOneVector(f, 2)
            self._meshcat.SetTransform(path, RigidTransform(R, p_W - length * f / norm), t)
            self._set_arrow(path, length, PUSH_RADIUS, t)
