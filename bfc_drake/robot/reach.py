"""The kinematic reach of a robot: bounds, from its model, on distances in any posture.

`kinematic_reach(robot)` (`KinematicReach`): the robot's mass, a bound on the distance
from each contact frame to the CoM and one between each pair of contact frames, valid in
every configuration (the scenario's checks refuse a stance beyond them before the inverse
kinematics tries, `config.validation`).
"""

import dataclasses as dc
import functools

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

from bfc_drake.robot.record import Robot


@dc.dataclass(frozen=True)
class KinematicReach:
    """Upper bounds, from the model, on distances between points of the robot in any posture.

    Along the kinematic tree from a point on one body to a point on another, every
    segment joins two points fixed on one body (a revolute joint keeps the origins of
    its two frames together, a weld keeps them at a fixed offset), so the straight
    distance between the two points is at most the sum of the segments' lengths, in
    any configuration (triangle inequality).

    Args:
        mass: the robot's mass (kg).
        com: for each contact, a bound on the distance from its contact frame to the
            CoM: Σ_b m_b·(path length from the contact frame to body b's CoM) / mass.
        contacts: for each pair of contacts (a, b) with a before b in the robot's
            `contacts`, a bound on the distance between their contact frames.
    """

    mass: float
    com: dict
    contacts: dict


def _path_to_base(plant: MultibodyPlant, ctx, body, p_W, base_body: str) -> list:
    """[(body index, point in world)] from `p_W` (fixed on `body`) up to the base body.

    Consecutive entries lie on one rigid body, or are the two frames of one joint.
    """
    by_child = {}
    for i in plant.GetJointIndices():
        joint = plant.get_joint(i)
        by_child[joint.child_body().index()] = joint
    base = plant.GetBodyByName(base_body).index()
    points = [(body.index(), np.asarray(p_W, float))]
    while body.index() != base:
        joint = by_child[body.index()]
        if joint.type_name() not in ("revolute", "weld"):
            raise TypeError(f"joint {joint.name()} ({joint.type_name()}): the reach bound takes "
                            "revolute and weld joints only")
        points.append((body.index(), joint.frame_on_child().CalcPoseInWorld(ctx).translation()))
        body = joint.parent_body()
        points.append((body.index(), joint.frame_on_parent().CalcPoseInWorld(ctx).translation()))
    return points


def _path_length(a: list, b: list) -> float:
    """Length of the tree path between the first points of two `_path_to_base` lists."""
    bodies_b = [body for body, _ in b]
    for i, (body, p) in enumerate(a):
        if body in bodies_b:
            j = bodies_b.index(body)
            length_a = sum(np.linalg.norm(a[k + 1][1] - a[k][1]) for k in range(i))
            length_b = sum(np.linalg.norm(b[k + 1][1] - b[k][1]) for k in range(j))
            return float(length_a + length_b + np.linalg.norm(p - b[j][1]))
    raise ValueError("the two points share no body on their way to the base")


@functools.cache
def kinematic_reach(robot: Robot) -> KinematicReach:
    """`robot`'s `KinematicReach`, measured on its model at the zero configuration (once
    per robot)."""
    plant = robot.make_controller_plant()
    ctx = plant.CreateDefaultContext()
    frames = {}
    for name, spec in robot.contacts.items():
        frame = plant.GetFrameByName(spec.frame)
        frames[name] = _path_to_base(plant, ctx, frame.body(), frame.CalcPoseInWorld(ctx).translation(),
                                     robot.base_body)
    masses = []
    for i in range(1, plant.num_bodies()):  # 0 is the world
        body = plant.get_body(BodyIndex(i))
        m = body.default_mass()
        if m > 0:
            p = body.EvalPoseInWorld(ctx).multiply(body.default_com())
            masses.append((m, _path_to_base(plant, ctx, body, p, robot.base_body)))
    total = sum(m for m, _ in masses)
    com = {name: sum(m * _path_length(path, other) for m, other in masses) / total
           for name, path in frames.items()}
    names = list(robot.contacts)
    contacts = {(a, b): _path_length(frames[a], frames[b])
                for k, a in enumerate(names) for b in names[k + 1:]}
    return KinematicReach(mass=total, com=com, contacts=contacts)
