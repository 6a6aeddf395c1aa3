"""The humanoid: model file, contact names, sensor welds, initial posture.

The model (`models/humanoid.sdf`, package `bfc_models`) has a floating base `pelvis`
and 26 actuated joints: 6 per leg, 7 per arm (paper §V). Each sole and palm is a
link welded to its limb; the weld is the 6-axis F/T sensor, and its child frame is
the contact frame at the centre of the contact surface (z along the normal from the
environment into the limb).
"""

import dataclasses as dc

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve

from bfc_drake.contact_model import MODELS_DIR, PALM_SIZE, SOLE_SIZE

PACKAGE_XML = MODELS_DIR / "package.xml"
ROBOT_URL = "package://bfc_models/humanoid.sdf"
BASE_BODY = "pelvis"


@dc.dataclass(frozen=True)
class ContactSpec:
    """Where a contact lives on the robot."""

    name: str
    kind: str  # "sole" or "palm"
    body: str  # the sole or palm link
    frame: str  # contact frame
    weld: str  # F/T sensor weld joint
    size: tuple[float, float]  # contact face (x, y) in the contact frame

    @property
    def half_size(self) -> tuple[float, float]:
        return self.size[0] / 2, self.size[1] / 2


CONTACTS = {
    "RF": ContactSpec("RF", "sole", "r_sole", "RF_contact", "r_ankle_ft", SOLE_SIZE),
    "LF": ContactSpec("LF", "sole", "l_sole", "LF_contact", "l_ankle_ft", SOLE_SIZE),
    "RH": ContactSpec("RH", "palm", "r_palm", "RH_contact", "r_wrist_ft", PALM_SIZE),
    "LH": ContactSpec("LH", "palm", "l_palm", "LH_contact", "l_wrist_ft", PALM_SIZE),
}

# A half-sitting posture (paper Fig. 2a), used as the IK seed and posture reference.
HALF_SITTING = {
    "hip_pitch": -0.35,
    "knee": 0.70,
    "ankle_pitch": -0.35,
    "shoulder_pitch": 0.1,
    "shoulder_roll": 0.15,
    "elbow": -0.4,
}
# Arms reaching forward to a support (scenarios b and c): the IK seed for hands.
REACHING_ARM = {"shoulder_pitch": -0.7, "shoulder_roll": 0.1, "elbow": -0.9, "wrist_pitch": 1.0}


def add_robot(plant: MultibodyPlant):
    """Parse the humanoid into `plant` and return its model instance."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    (robot,) = parser.AddModels(url=ROBOT_URL)
    return robot


def make_controller_plant() -> MultibodyPlant:
    """A continuous plant with only the robot: the controller's own model."""
    plant = MultibodyPlant(time_step=0.0)
    add_robot(plant)
    plant.Finalize()
    return plant


def contact_pose_target(position, rpy_deg) -> RigidTransform:
    return RigidTransform(RollPitchYaw(np.radians(rpy_deg)), np.asarray(position, float))


def nominal_positions(
    plant: MultibodyPlant, base_height: float = 0.78, reaching=()
) -> np.ndarray:
    """q of the half-sitting seed (base upright at `base_height`).

    `reaching` lists the sides ("r", "l") whose arm reaches forward to a support.
    """
    ctx = plant.CreateDefaultContext()
    for side in ("r", "l"):
        sign = 1.0 if side == "l" else -1.0
        posture = dict(HALF_SITTING, **(REACHING_ARM if side in reaching else {}))
        for joint, value in posture.items():
            name = f"{side}_{joint}"
            if plant.HasJointNamed(name):
                v = value * sign if "roll" in joint else value
                plant.GetJointByName(name).set_angle(ctx, v)
    base = plant.GetBodyByName(BASE_BODY)
    plant.SetFreeBodyPose(ctx, base, RigidTransform([0.0, 0.0, base_height]))
    return plant.GetPositions(ctx)


@dc.dataclass
class InitialPosture:
    q: np.ndarray
    com: np.ndarray
    contact_errors: dict  # name -> (position error m, angle error rad)


def solve_initial_posture(
    plant: MultibodyPlant,
    contact_targets: dict[str, RigidTransform],
    com_target: np.ndarray,
    base_rpy_deg=(0.0, 0.0, 0.0),
    tol_position: float = 1e-5,
    tol_angle: float = 1e-4,
    free_yaw=(),
) -> InitialPosture:
    """Drake's `InverseKinematics`: contacts at their targets, CoM at its target.

    The base orientation is held near `base_rpy_deg` and the joints near the
    half-sitting seed, which selects a natural posture among the redundant ones.
    Contacts named in `free_yaw` only align their normal (z axis): their rotation
    about it is left to the IK.
    """
    ik = InverseKinematics(plant, with_joint_limits=True)
    q = ik.q()
    world = plant.world_frame()
    for name, X_WC in contact_targets.items():
        frame = plant.GetFrameByName(CONTACTS[name].frame)
        p = X_WC.translation()
        ik.AddPositionConstraint(frame, [0, 0, 0], world, p - tol_position, p + tol_position)
        if name in free_yaw:
            normal = X_WC.rotation().col(2)
            ik.AddAngleBetweenVectorsConstraint(frame, [0, 0, 1], world, normal, 0.0, tol_angle)
        else:
            ik.AddOrientationConstraint(frame, RotationMatrix(), world, X_WC.rotation(), tol_angle)
    ik.AddOrientationConstraint(
        plant.GetFrameByName(BASE_BODY),
        RotationMatrix(),
        world,
        RotationMatrix(RollPitchYaw(np.radians(base_rpy_deg))),
        0.02,
    )
    com_target = np.asarray(com_target, float)
    prog = ik.get_mutable_prog()
    p_com = prog.NewContinuousVariables(3, "p_com")
    prog.AddBoundingBoxConstraint(com_target - 1e-4, com_target + 1e-4, p_com)
    com_constraint = ComPositionConstraint(plant, None, world, ik.context())
    prog.AddConstraint(com_constraint, np.concatenate([q, p_com]))
    reaching = [CONTACTS[n].body[0] for n in contact_targets if CONTACTS[n].kind == "palm"]
    seed = nominal_positions(plant, base_height=com_target[2], reaching=reaching)
    # Joints near the half-sitting seed; the base is free (weight 0 on its 7 q's).
    weights = np.ones(len(seed))
    base = plant.GetBodyByName(BASE_BODY)
    start = base.floating_positions_start()
    weights[start : start + 7] = 0.0
    prog.AddQuadraticErrorCost(np.diag(weights), seed, q)
    prog.SetInitialGuess(p_com, com_target)
    # Retry from perturbed seeds (deterministic) if SNOPT stops in a local minimum.
    rng = np.random.default_rng(0)
    for attempt in range(8):
        guess = seed if attempt == 0 else _perturb(plant, seed, rng, 0.3)
        prog.SetInitialGuess(q, guess)
        result = Solve(prog)
        if result.is_success():
            break
    if not result.is_success():
        raise RuntimeError(
            f"inverse kinematics found no initial posture ({result.get_solver_id().name()}): "
            "check the contact placements and the CoM target"
        )
    q_sol = result.GetSolution(q)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q_sol)
    errors = {}
    for name, X_WC in contact_targets.items():
        X = plant.GetFrameByName(CONTACTS[name].frame).CalcPoseInWorld(ctx)
        dp = np.linalg.norm(X.translation() - X_WC.translation())
        if name in free_yaw:
            dR = np.arccos(np.clip(X.rotation().col(2) @ X_WC.rotation().col(2), -1, 1))
        else:
            dR = X.rotation().inverse().multiply(X_WC.rotation()).ToAngleAxis().angle()
        errors[name] = (float(dp), float(dR))
    com = plant.CalcCenterOfMassPositionInWorld(ctx)
    return InitialPosture(q=q_sol, com=com, contact_errors=errors)


def _perturb(plant: MultibodyPlant, q: np.ndarray, rng, scale: float) -> np.ndarray:
    """The seed with its joint angles perturbed (the base untouched)."""
    out = q.copy()
    for i in plant.GetJointIndices():
        j = plant.get_joint(i)
        if j.num_positions() == 1:
            k = j.position_start()
            out[k] = np.clip(out[k] + scale * rng.standard_normal(),
                             j.position_lower_limits()[0], j.position_upper_limits()[0])
    return out
