"""`compliant_shear`: a tangential spring-damper in series with stiction (docs/compliant_shear.md).

The reduced model (paper §III.B, eqs. 4–5) puts an isotropic 6-D Kelvin–Voigt spring
at every contact: K_f,p, K_f,d along x, y, z and K_t,p, K_t,d about roll, pitch, yaw
(Table I). The default plant has the normal, roll and pitch springs (hydroelastic,
`robot/contact_model.py`) but holds x, y and yaw rigidly by SAP stiction. This module
makes the remaining three springs physical, as a rubber sole:

    limb ── F/T weld ── sole/palm link ──[x, y, yaw spring-damper]── pad ── patches ~ half space

Per contact a light pad body (`PadConfig.mass`) hangs below the sole or palm link
through a prismatic x, a prismatic y and a revolute z joint in the contact frame
(two massless intermediate bodies). The contact's hydroelastic patches are
registered on the pad instead of the link (`environment.add_contacts(...,
patch_bodies=...)`), so friction holds the pad and the joints deflect. Each joint
has an actuator with SAP's implicit PD controller (`JointActuator.set_controller_gains`)
and desired state 0: the spring and the damper are solved implicitly in the 1 ms
step, as the contact springs are (an explicit force element such as
`LinearBushingRollPitchYaw` is not implicit in SAP, and k = 3e4 N/m, c = 1e3 N·s/m
on a 0.1 kg pad is far beyond an explicit step's stability limit). As for the
contacts (`contact_model.hydroelastic_parameters`), SAP's implicit step adds k·δt of
damping (the PD impulse uses q_{n+1} = q_n + δt·v_{n+1}), so the derivative gain is
c − k·δt.

The pads, joints and actuators form their own model instance (`shear_pads`): the
robot instance's state and ports are unchanged. The F/T reading (the weld's reaction
between limb and link) now carries the pad: its weight (m_pad·g, about 1 N for
0.1 kg) and its inertia m_pad·a; `ForceTorqueSensors` removes the link's weight only.

Call `add_shear_pads` before `plant.Finalize()` and `connect_shear_pads` (in a
diagram) or `fix_shear_pad_ports` (on a bare plant context) after it: without a
desired state the plant *disarms* the PD controllers (MultibodyPlant docs, "Actuation
input ports requirements") and the pads would slide freely.
"""

import dataclasses as dc

import numpy as np
from pydrake.multibody.tree import (
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
)
from pydrake.systems.primitives import ConstantVectorSource

from bfc_drake.config.schema import Scenario
from bfc_drake.robot.contact_model import (
    ContactStiffness,
    effective_stiffness,
    hydroelastic_parameters,
    patch_layout,
)

MODEL_INSTANCE = "shear_pads"
AXES = ("x", "y", "yaw")


@dc.dataclass(frozen=True)
class ShearSpring:
    """The tangential spring-damper of one contact, in its contact frame.

    Args:
        k_xy: tangential stiffness K_f,p along x and y (N/m), Table I.
        c_xy: tangential damping K_f,d along x and y (N·s/m), Table I.
        k_yaw: torsional stiffness K_t,p about the normal (N·m/rad), Table I.
        c_yaw: torsional damping K_t,d about the normal (N·m·s/rad), Table I.
    """

    k_xy: float
    c_xy: float
    k_yaw: float
    c_yaw: float

    def gains(self, axis: str, time_step: float) -> PdControllerGains:
        """SAP PD gains that give this spring and damper: d = c − k·δt (see module)."""
        k, c = (self.k_yaw, self.c_yaw) if axis == "yaw" else (self.k_xy, self.c_xy)
        d = c - k * time_step
        if k <= 0 or d <= 0:
            raise ValueError(f"shear {axis}: need k > 0 and c > k·δt (k = {k}, c = {c}, "
                             f"δt = {time_step}): SAP adds k·δt of damping by itself")
        return PdControllerGains(p=k, d=d)


@dc.dataclass(frozen=True)
class PadConfig:
    """The pad body under each sole or palm.

    Args:
        mass: pad mass (kg); it is in series between the spring and the contact.
        thickness: only for the pad's inertia (a box of the contact face's size).
    """

    mass: float = 0.1
    thickness: float = 0.01


def shear_springs_like_model(scenario: Scenario, stiffness: dict[str, ContactStiffness]
                             ) -> dict[str, ShearSpring]:
    """The springs the controller's reduced model assumes (isotropic Table I).

    `contact_model.controller_stiffness_matrices` with `tangential_ratio = 1` and no
    model error: K_f,p and K_f,d along x, y as along z (the scenario's `stiffness`
    and `damping`), and about yaw the mean of the plant's roll and pitch values (Table
    I gives one K_t,p for all three axes; the plant's roll and pitch come from the
    patches, `contact_model.effective_stiffness`). The plant then has the reduced
    model's 6-D spring in every direction.
    """
    out = {}
    for c in scenario.contacts:
        s = stiffness[c.name]
        out[c.name] = ShearSpring(
            k_xy=c.stiffness, c_xy=c.damping,
            k_yaw=0.5 * float(s.angular_stiffness[:2].sum()),
            c_yaw=0.5 * float(s.angular_damping[:2].sum()),
        )
    return out


def predicted_rotational_stiffness(scenario: Scenario) -> dict[str, ContactStiffness]:
    """`contact_model.effective_stiffness` of each contact, before any plant exists."""
    out = {}
    robot = scenario.robot.load()
    for c in scenario.contacts:
        spec = robot.contacts[c.name]
        patches = patch_layout(spec.kind, scenario.contact_layout, spec.size)
        params = hydroelastic_parameters(c.stiffness, c.damping, patches, scenario.time_step,
                                         friction=c.friction)
        out[c.name] = effective_stiffness(params, patches, scenario.time_step,
                                          scenario.contact_surface_representation)
    return out


@dc.dataclass
class ShearPads:
    """What `add_shear_pads` added."""

    instance: object  # ModelInstanceIndex of `shear_pads`
    pads: dict  # contact name -> pad RigidBody (where its patches go)
    joints: dict  # contact name -> (x, y, yaw) joints
    springs: dict  # contact name -> ShearSpring
    pad: PadConfig


def add_shear_pads(plant, scenario: Scenario, springs: dict[str, ShearSpring] | None = None,
                   pad: PadConfig | None = None) -> ShearPads:
    """Add a pad on x, y, yaw spring-dampers under each contact's sole or palm link.

    Call before `plant.Finalize()`; pass `result.pads` to `environment.add_contacts`
    as `patch_bodies`. `springs` defaults to `shear_springs_like_model`. The joints
    start at 0 (pad and link aligned). On a continuous plant (time_step 0) the joints
    get no PD gains (Drake supports them only in discrete plants): only for static
    geometry checks (`measure_pad_contact_stiffness`), the pads are then free.
    """
    pad = pad or PadConfig()
    if springs is None:
        springs = shear_springs_like_model(scenario, predicted_rotational_stiffness(scenario))
    instance = plant.AddModelInstance(MODEL_INSTANCE)
    dt = plant.time_step()
    pads, joints = {}, {}
    robot = scenario.robot.load()
    for c in scenario.contacts:
        spec = robot.contacts[c.name]
        link = plant.GetBodyByName(spec.body)
        zero = SpatialInertia.Zero()
        bx = plant.AddRigidBody(f"{c.name}_shear_x", instance, zero)
        by = plant.AddRigidBody(f"{c.name}_shear_y", instance, zero)
        M = SpatialInertia.SolidBoxWithMass(pad.mass, *spec.size, pad.thickness)
        body = plant.AddRigidBody(f"{c.name}_pad", instance, M)
        jx = plant.AddJoint(PrismaticJoint(f"{c.name}_shear_x", link.body_frame(), bx.body_frame(),
                                           [1.0, 0.0, 0.0]))
        jy = plant.AddJoint(PrismaticJoint(f"{c.name}_shear_y", bx.body_frame(), by.body_frame(),
                                           [0.0, 1.0, 0.0]))
        jz = plant.AddJoint(RevoluteJoint(f"{c.name}_shear_yaw", by.body_frame(), body.body_frame(),
                                          [0.0, 0.0, 1.0]))
        for axis, joint in zip(AXES, (jx, jy, jz), strict=True):
            actuator = plant.AddJointActuator(f"{c.name}_shear_{axis}", joint)
            if dt > 0:
                actuator.set_controller_gains(springs[c.name].gains(axis, dt))
        pads[c.name], joints[c.name] = body, (jx, jy, jz)
    return ShearPads(instance, pads, joints, springs, pad)


def desired_state(plant, pads: ShearPads) -> np.ndarray:
    """Desired state of the pads' PD controllers: all zero (the unloaded spring)."""
    return np.zeros(2 * plant.num_actuators(pads.instance))


def connect_shear_pads(builder, plant, pads: ShearPads):
    """Feed the pads' desired-state port a constant 0 (arms the springs). After Finalize."""
    source = builder.AddNamedSystem("shear_pads_desired_state",
                                    ConstantVectorSource(desired_state(plant, pads)))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(pads.instance))
    return source


def fix_shear_pad_ports(plant, plant_context, pads: ShearPads) -> None:
    """The same as `connect_shear_pads`, for a plant whose port is not connected."""
    plant.get_desired_state_input_port(pads.instance).FixValue(plant_context,
                                                              desired_state(plant, pads))


def pad_deflections(plant, plant_context, pads: ShearPads) -> dict[str, np.ndarray]:
    """(x, y, yaw) of each pad relative to its link, in the contact frame (m, m, rad)."""
    return {n: np.array([j.GetOnePosition(plant_context) for j in js])
            for n, js in pads.joints.items()}


