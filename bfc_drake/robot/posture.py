"""A robot's initial posture: its seed, and the inverse kinematics on its contacts.

`nominal_positions(robot, plant)` is the posture seed's q (`Robot.seed_angles`, base
upright); `solve_initial_posture(robot, plant, targets, com)` places the contact frames
at their targets and the CoM at its target with Drake's `InverseKinematics`, near that
seed (`InitialPosture`; `InitialPostureError` when it finds none).
"""

import dataclasses as dc

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve

from bfc_drake.robot.record import Robot


def contact_pose_target(position, rpy_deg) -> RigidTransform:
    """The pose of a contact frame placed at `position` with roll-pitch-yaw `rpy_deg`."""
    return RigidTransform(RollPitchYaw(np.radians(rpy_deg)), np.asarray(position, float))


def nominal_positions(
    robot: Robot, plant: MultibodyPlant, base_height: float = 0.78, reaching=()
) -> np.ndarray:
    """q of `robot`'s posture seed (`Robot.seed_angles`; base upright at `base_height`).

    `reaching` lists the sides (`r`, `l`) whose arm reaches forward to a support.
    """
    ctx = plant.CreateDefaultContext()
    for name, value in robot.seed_angles(reaching).items():
        if plant.HasJointNamed(name):
            plant.GetJointByName(name).set_angle(ctx, value)
    base = plant.GetBodyByName(robot.base_body)
    plant.SetFreeBodyPose(ctx, base, RigidTransform([0.0, 0.0, base_height]))
    return plant.GetPositions(ctx)


class InitialPostureError(RuntimeError):
    """The inverse kinematics found no initial posture: bad input (`config.design_errors`)."""


@dc.dataclass
class InitialPosture:
    q: np.ndarray
    com: np.ndarray
    contact_errors: dict  # name -> (position error m, angle error rad)


def solve_initial_posture(
    robot: Robot,
    plant: MultibodyPlant,
    contact_targets: dict[str, RigidTransform],
    com_target: np.ndarray,
    base_rpy_deg=(0.0, 0.0, 0.0),
    tol_position: float = 1e-5,
    tol_angle: float = 1e-4,
    free_yaw=(),
) -> InitialPosture:
    """Drake's `InverseKinematics` on `robot`'s model in `plant`: contacts at their
    targets, CoM at its target.

    The base orientation is held near `base_rpy_deg` and the joints near the
    robot's posture seed, which selects a natural posture among the redundant ones.
    Contacts named in `free_yaw` only align their normal (z axis): their rotation
    about it is left to the IK.
    """
    ik = InverseKinematics(plant, with_joint_limits=True)
    q = ik.q()
    world = plant.world_frame()
    for name, X_WC in contact_targets.items():
        frame = plant.GetFrameByName(robot.contacts[name].frame)
        p = X_WC.translation()
        ik.AddPositionConstraint(frame, [0, 0, 0], world, p - tol_position, p + tol_position)
        if name in free_yaw:
            normal = X_WC.rotation().col(2)
            ik.AddAngleBetweenVectorsConstraint(frame, [0, 0, 1], world, normal, 0.0, tol_angle)
        else:
            ik.AddOrientationConstraint(frame, RotationMatrix(), world, X_WC.rotation(), tol_angle)
    ik.AddOrientationConstraint(
        plant.GetFrameByName(robot.base_body),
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
    reaching = [robot.contacts[n].side for n in contact_targets if robot.contacts[n].kind == "palm"]
    seed = nominal_positions(robot, plant, base_height=com_target[2], reaching=reaching)
    # Joints near the posture seed; the base is free (weight 0 on its 7 q's).
    weights = np.ones(len(seed))
    base = plant.GetBodyByName(robot.base_body)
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
        raise InitialPostureError(
            f"inverse kinematics ({result.get_solver_id().name()}, 8 starts) cannot place the contact "
            "frames at their targets (pressed by their static deflections with initial.preload), the "
            "CoM at its target and the base at its orientation within the joint limits"
        )
    q_sol = result.GetSolution(q)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q_sol)
    errors = {}
    for name, X_WC in contact_targets.items():
        X = plant.GetFrameByName(robot.contacts[name].frame).CalcPoseInWorld(ctx)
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
