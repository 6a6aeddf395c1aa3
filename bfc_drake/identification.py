"""Identify each contact's stiffness (and damping) in a Drake plant.

The measured numbers are compared with what `robot/contact_model.py` predicts
(`effective_stiffness`) and with what the scenario asks for: each contact's
effective 6-D stiffness, identified in the plant (docs/modelling_notes.md §9).

**Static stiffness** (`measure_contact_stiffness`): the same plant as the closed loop
builds (`plant.assembly.assemble_plant`) but *continuous* (time_step = 0), so its
contact results are a pure function of the state and do not depend on a solver.
The scenario is reduced to the one contact measured, so only its half space exists.
The robot is moved rigidly (its floating base) so that the contact frame sits at a
chosen depth δ below the undeformed support surface, with a small tilt θ about the
contact frame's x or y axis. The hydroelastic wrench on the sole or palm, about the
contact-frame origin and in the contact frame, then gives, by central differences,

    k_z = ΔF_z/Δδ,   k_roll = −ΔM_x/Δθ_x,   k_pitch = −ΔM_y/Δθ_y.

**Damping** (`measure_contact_damping`): the real discrete SAP plant, with every
robot joint locked (a rigid robot), standing on the scenario's contacts after a
small kick. SAP's linear Kelvin–Voigt contact gives, per contact and step,
F_k = k·δ_{k−1} + c·δ̇_k (see the function), so a least-squares fit of the logged
forces and moments returns k and the effective damping c, to compare with the
requested damping and with `effective_stiffness` (c = (τ_patch + τ_half + δt)·k).

**Creep** (`measure_creep`): the tangential creep velocity of a rigid robot under a
steady tangential load, with regularized friction. **Shear stiffness**
(`measure_shear_stiffness`): the `compliant_shear` pads' x, y and yaw springs,
fitted after a release from a pre-deflection.

The plants are `plant.assembly.make_contact_plant`'s (or `make_shear_contact_plant`'s).
"""

import dataclasses as dc

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from bfc_drake.config.schema import Scenario
from bfc_drake.plant.assembly import ContactPlant, make_contact_plant, make_shear_contact_plant
from bfc_drake.plant.compliant_shear import PadConfig, ShearPads, ShearSpring
from bfc_drake.plant.environment import static_contact_loads
from bfc_drake.plant.posture import initial_posture
from bfc_drake.plant.slip import tangential_slip


def contact_wrench(plant, plant_context, contact, body) -> np.ndarray:
    """(f, m) the contact's half space applies to `body`, about the body's contact frame.

    The moment is taken about the contact-frame origin; both are expressed in the
    contact frame (the sole or palm frame: `Contact.frame`). Only the
    contact surfaces between this contact's patches and its half space are summed.
    """
    results = plant.get_contact_results_output_port().Eval(plant_context)
    X_WC = body.EvalPoseInWorld(plant_context)
    p_WC = X_WC.translation()
    patches = set(contact.patch_ids)
    f_W = np.zeros(3)
    m_W = np.zeros(3)
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        s = info.contact_surface()
        if s.id_M() in patches and s.id_N() == contact.half_space_id:
            sign = 1.0  # F_Ac_W acts on the body of id_M: the patch
        elif s.id_N() in patches and s.id_M() == contact.half_space_id:
            sign = -1.0
        else:
            continue
        F = info.F_Ac_W()
        f = sign * F.translational()
        m = sign * F.rotational()  # about the surface centroid
        f_W += f
        m_W += m + np.cross(s.centroid() - p_WC, f)
    R = X_WC.rotation().matrix()
    return np.concatenate([R.T @ f_W, R.T @ m_W])


def _single_contact_scenario(scenario: Scenario, name: str) -> Scenario:
    contact = next((c for c in scenario.contacts if c.name == name), None)
    if contact is None:
        raise ValueError(f"scenario '{scenario.name}' has no contact '{name}' "
                         f"(has {[c.name for c in scenario.contacts]})")
    return dc.replace(scenario, contacts=[contact], pushes=[])


def static_depth(scenario: Scenario, name: str) -> float:
    """The static deflection of contact `name` in the scenario's stance (m).

    The preload `plant.posture.initial_posture` uses: least-norm wrenches that hold the
    robot at the initial CoM, divided by the contact's stiffness. 5 mm if the
    contact carries no load.
    """
    k = {c.name: c.stiffness for c in scenario.contacts}
    f = static_contact_loads(scenario)[name]
    return float(f / k[name]) if f > 1e-6 else 5e-3


def measure_contact_stiffness(
    scenario: Scenario,
    contact_name: str,
    depth: float | None = None,
    tilt: float = 2e-3,
    d_depth: float = 2e-4,
    with_supports: bool = True,
    make_plant=None,
) -> dict:
    """Measured static stiffness of one contact, and the prediction of robot/contact_model.py.

    Args:
        scenario: gives the contact's placement, stiffness, layout and surface
            representation; only the contact named is built.
        contact_name: RF, LF, RH or LH.
        depth: penetration at which to differentiate (m); None = the static
            deflection of the scenario's stance (`static_depth`).
        tilt: ± tilt for the rotational central differences (rad).
        d_depth: ± depth step for the normal central difference (m).
        make_plant: builds the plant, `make_plant(scenario, time_step=...,
            with_supports=...) -> ContactPlant`; None = `make_contact_plant`. The
            wrench is read on `ContactPlant.patch_body` (e.g. a compliant_shear pad,
            at rest on the sole).

    Returns a dict with `requested` (the scenario's k_z), `measured` and
    `predicted` (each {k_z, k_roll, k_pitch}; `measured` also `k_roll_pitch`, the
    roll moment per pitch tilt, which the triangulation's diagonals make non-zero
    with `polygon`), the `depth_m` used and the measured `normal_force_n` there.
    """
    single = _single_contact_scenario(scenario, contact_name)
    if depth is None:
        depth = static_depth(scenario, contact_name)
    cp = (make_plant or make_contact_plant)(single, time_step=0.0, with_supports=with_supports)
    plant, contact = cp.plant, cp.contacts[contact_name]
    body = cp.patch_body(contact_name)
    base = plant.GetBodyByName(cp.robot_spec.base_body)
    root = cp.diagram.CreateDefaultContext()
    ctx = plant.GetMyMutableContextFromRoot(root)
    X_WC0 = body.EvalPoseInWorld(ctx)
    X_WB0 = base.EvalPoseInWorld(ctx)
    X_CB = X_WC0.inverse() @ X_WB0
    X_WS = contact.X_WC  # undeformed support surface, z = outward normal

    def wrench(delta, rx=0.0, ry=0.0):
        R = RotationMatrix.MakeXRotation(rx) @ RotationMatrix.MakeYRotation(ry)
        X_WC = X_WS @ RigidTransform([0.0, 0.0, -delta]) @ RigidTransform(R)
        plant.SetFreeBodyPose(ctx, base, X_WC @ X_CB)
        return contact_wrench(plant, ctx, contact, body)

    w0 = wrench(depth)
    kz = (wrench(depth + d_depth)[2] - wrench(depth - d_depth)[2]) / (2 * d_depth)
    k_roll = -(wrench(depth, rx=tilt)[3] - wrench(depth, rx=-tilt)[3]) / (2 * tilt)
    w_py, w_my = wrench(depth, ry=tilt), wrench(depth, ry=-tilt)
    k_pitch = -(w_py[4] - w_my[4]) / (2 * tilt)
    k_roll_pitch = -(w_py[3] - w_my[3]) / (2 * tilt)  # roll moment from a pitch tilt
    pred = contact.stiffness
    requested = next(c.stiffness for c in scenario.contacts if c.name == contact_name)
    return {
        "contact": contact_name,
        "layout": scenario.contact_layout,
        "representation": scenario.contact_surface_representation,
        "depth_m": depth,
        "normal_force_n": float(w0[2]),
        "requested": {"k_z": requested},
        "measured": {"k_z": float(kz), "k_roll": float(k_roll), "k_pitch": float(k_pitch),
                     "k_roll_pitch": float(k_roll_pitch)},
        "predicted": {
            "k_z": float(pred.linear_stiffness[2]),
            "k_roll": float(pred.angular_stiffness[0]),
            "k_pitch": float(pred.angular_stiffness[1]),
        },
        "hydroelastic_modulus": contact.params.hydroelastic_modulus,
        "slab_thickness": contact.params.slab_thickness,
    }


def locked_robot_simulator(cp: ContactPlant, q0):
    """A Simulator of `cp` with the robot rigid: at q0, zero torques, every joint locked.

    Returns (simulator, plant context). Used by the identification experiments (the
    kick, the creep, `compliant_shear`'s spring release).
    """
    plant = cp.plant
    sim = Simulator(cp.diagram)
    ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    plant.get_actuation_input_port(cp.robot).FixValue(ctx, np.zeros(plant.num_actuated_dofs(cp.robot)))
    plant.SetPositions(ctx, cp.robot, q0)
    for i in plant.GetJointIndices(cp.robot):
        joint = plant.get_joint(i)
        if joint.num_velocities() == 1:
            joint.Lock(ctx)
    return sim, ctx


def _rigid_kick_response(scenario: Scenario, cp: ContactPlant, q0, kick, duration):
    """Per contact: (depth, roll, pitch), their rates and (F_z, −M_x, −M_y), per step."""
    plant = cp.plant
    sim, ctx = locked_robot_simulator(cp, q0)
    base = plant.GetBodyByName(cp.robot_spec.base_body)
    v = np.zeros(plant.num_velocities())
    iv = base.floating_velocities_start_in_v()
    v[iv:iv + 2] = kick[:2]
    v[iv + 5] = kick[2]
    plant.SetVelocities(ctx, v)
    names = [c.name for c in scenario.contacts]
    bodies = {n: cp.patch_body(n) for n in names}
    dt = plant.time_step()
    steps = int(round(duration / dt))
    pos = {n: np.zeros((steps + 1, 3)) for n in names}
    rate = {n: np.zeros((steps + 1, 3)) for n in names}
    load = {n: np.zeros((steps + 1, 3)) for n in names}
    sim.Initialize()
    for k in range(steps + 1):
        if k > 0:
            sim.AdvanceTo(k * dt)
        for n in names:
            g = cp.contacts[n]
            R_WS = g.X_WC.rotation().matrix()
            X = bodies[n].EvalPoseInWorld(ctx)
            V = bodies[n].EvalSpatialVelocityInWorld(ctx)
            R_WC = X.rotation().matrix()
            R_SC = R_WS.T @ R_WC
            tilt = 0.5 * np.array([R_SC[2, 1] - R_SC[1, 2], R_SC[0, 2] - R_SC[2, 0]])
            w_C = R_WC.T @ V.rotational()
            pos[n][k] = [-(X.translation() - g.X_WC.translation()) @ R_WS[:, 2], *tilt]
            rate[n][k] = [-V.translational() @ R_WS[:, 2], w_C[0], w_C[1]]
            w = contact_wrench(plant, ctx, g, bodies[n])
            load[n][k] = [w[2], -w[3], -w[4]]
    return pos, rate, load


def measure_contact_damping(scenario: Scenario, duration: float = 0.3, omega: float = 0.05,
                            v_z: float = 0.02, make_plant=None) -> dict:
    """Stiffness and damping of each contact (normal, roll, pitch), fitted in the SAP plant.

    The robot stands rigid (all its joints locked) in the scenario's initial posture
    on all the scenario's contacts, and gets an initial base velocity: v_z upwards
    plus `omega` about world x (one run) or y (another run). The plant's output
    ports are sampled: the contact results read at step k belong to the step from
    x_{k−1} to x_k, whose SAP compliant impulse is k·(φ_{k−1} + δt·φ̇_k) + τ·k·φ̇_k.
    So each contact's normal force is fitted as F_k = k·δ_{k−1} + c·δ̇_k, with δ the
    contact frame's depth below its support surface, and its moments alike as
    M_k = −k_rot·θ_{k−1} − c_rot·θ̇_k (θ the axis-sine tilt of the contact frame
    from the support frame about its x (roll run) or y (pitch run)). Then
    c = (τ + δt)·k, the damping the scenario requests and `effective_stiffness`
    predicts.

    Meant for stances where the rigid robot moves cleanly (two feet); with four
    contacts the statically indeterminate stance moves by < 0.1 mm and the fit is
    poor.

    `make_plant(scenario) -> ContactPlant` replaces `make_contact_plant` (e.g. with
    compliant_shear pads; the wrench and pose are read on `ContactPlant.patch_body`).

    Returns per contact {requested, measured, predicted}, each with k_z and c_z
    (measured and predicted also k_roll, c_roll, k_pitch, c_pitch).
    """
    cp = (make_plant or make_contact_plant)(scenario)
    q0 = initial_posture(scenario, scenario.robot.load().make_controller_plant()).q
    roll = _rigid_kick_response(scenario, cp, q0, (omega, 0.0, v_z), duration)
    pitch = _rigid_kick_response(scenario, cp, q0, (0.0, omega, v_z), duration)

    def fit(run, n, axis):
        pos, rate, load = (r[n] for r in run)
        A = np.column_stack([pos[:-1, axis], rate[1:, axis]])
        (k_fit, c_fit), *_ = np.linalg.lstsq(A, load[1:, axis], rcond=None)
        return float(k_fit), float(c_fit)

    out = {}
    for c in scenario.contacts:
        n = c.name
        kz, cz = fit(roll, n, 0)
        kr, cr = fit(roll, n, 1)
        kp, cpitch = fit(pitch, n, 2)
        pred = cp.contacts[n].stiffness
        out[n] = {
            "requested": {"k_z": c.stiffness, "c_z": c.damping},
            "measured": {"k_z": kz, "c_z": cz, "k_roll": kr, "c_roll": cr, "k_pitch": kp,
                         "c_pitch": cpitch},
            "predicted": {
                "k_z": float(pred.linear_stiffness[2]), "c_z": float(pred.linear_damping[2]),
                "k_roll": float(pred.angular_stiffness[0]), "c_roll": float(pred.angular_damping[0]),
                "k_pitch": float(pred.angular_stiffness[1]),
                "c_pitch": float(pred.angular_damping[1]),
            },
            "depth_range_m": [float(roll[0][n][:, 0].min()), float(roll[0][n][:, 0].max())],
        }
    return out


def measure_creep(scenario: Scenario, load_ratio: float = 0.3, direction=(1.0, 0.0, 0.0),
                  duration: float = 0.6, settle: float = 0.2) -> dict:
    """Tangential creep of the scenario's contacts under a steady tangential load, in the plant.

    The robot stands rigid (its joints locked) in the initial posture on the
    scenario's contacts. From t = 0, each contact's sole or palm is pushed at its
    contact-frame origin, along `direction` projected on its support plane, with
    `load_ratio`·μ·f_n (f_n its static load, `environment.static_contact_loads`). A
    rigid robot creeps as one body, so Σ f_t = load_ratio·μ·Σ f_n whatever the load
    distribution, and with Drake's regularized friction
    (f_t = μ f_n s/√(1 + s²), s = v_t/v_s) the creep velocity is
    v_t = v_s·r/√(1 − r²), r = load_ratio: 0.3145·v_s at r = 0.3.

    With `stiction` (SAP) the contact sticks: v_t is near zero.

    Returns the mean tangential speed of each contact frame over [settle, duration]
    (`creep_velocity_m_s`), their displacement in the support plane at the end
    (`slip_m`, by `slip.tangential_slip`), the expectation `v_s·r/√(1 − r²)` and the
    first-order v_s·r (`expected_linear_m_s`).
    """
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce

    cp = make_contact_plant(scenario)
    plant = cp.plant
    q0 = initial_posture(scenario, scenario.robot.load().make_controller_plant()).q
    loads = static_contact_loads(scenario)
    names = [c.name for c in scenario.contacts]
    mu = {c.name: c.friction for c in scenario.contacts}
    forces = []
    frames = {n: plant.GetFrameByName(cp.contacts[n].frame) for n in names}
    for n in names:
        g = cp.contacts[n]
        normal = g.X_WC.rotation().col(2)
        d = np.asarray(direction, float)
        d = d - (d @ normal) * normal
        d /= np.linalg.norm(d)
        F = ExternallyAppliedSpatialForce()
        body = frames[n].body()
        F.body_index = body.index()
        F.p_BoBq_B = frames[n].GetFixedPoseInBodyFrame().translation()
        F.F_Bq_W = SpatialForce(np.zeros(3), load_ratio * mu[n] * max(loads[n], 0.0) * d)
        forces.append(F)
    sim, ctx = locked_robot_simulator(cp, q0)
    plant.get_applied_spatial_force_input_port().FixValue(ctx, forces)
    dt = plant.time_step()
    steps = int(round(duration / dt))
    p = np.zeros((steps + 1, len(names), 3))
    v = np.zeros_like(p)
    sim.Initialize()
    for k in range(steps + 1):
        if k > 0:
            sim.AdvanceTo(k * dt)
        for j, n in enumerate(names):
            p[k, j] = frames[n].CalcPoseInWorld(ctx).translation()
            v[k, j] = frames[n].CalcSpatialVelocityInWorld(ctx).translational()
    R_WS = np.array([cp.contacts[n].X_WC.rotation().matrix() for n in names])
    slip, speed = tangential_slip(p, v, R_WS)
    t = np.arange(steps + 1) * dt
    window = t >= settle
    v_s = scenario.plant.resolved_stiction_tolerance()
    r = load_ratio
    return {
        "friction_model": scenario.plant.friction_model,
        "stiction_tolerance_m_s": v_s,
        "load_ratio": r,
        "creep_velocity_m_s": {n: float(speed[window, j].mean()) for j, n in enumerate(names)},
        "slip_m": {n: float(np.linalg.norm(slip[-1, j])) for j, n in enumerate(names)},
        "duration_s": duration,
        "expected_m_s": None if v_s is None else v_s * r / np.sqrt(1 - r * r),
        "expected_linear_m_s": None if v_s is None else v_s * r,
    }


def _yaw(R: np.ndarray) -> float:
    return float(np.arctan2(R[1, 0] - R[0, 1], R[0, 0] + R[1, 1]))


def _tangential_release(scenario: Scenario, cp, pads: ShearPads, q0, offset, duration):
    """Rigid robot (joints locked) at rest on pre-deflected pads, released at t = 0.

    Every pad starts at `offset` = (x, y, yaw) in its joint coordinates (the spring
    deflected, the sole and the robot at rest). Per contact and sample: the spring
    deflection e = offset − (sole displacement from its start, support frame), its
    rate −(sole velocity), the contact wrench on the pad in the pad frame (f_x, f_y,
    m_z about the pad origin: along the springs) and the pad's own slip on the
    support (x, y, yaw), which e leaves out.
    """
    plant = cp.plant
    sim, ctx = locked_robot_simulator(cp, q0)
    q = plant.GetPositions(ctx)
    for joints in pads.joints.values():
        for joint, value in zip(joints, offset, strict=True):
            q[joint.position_start()] = value
    plant.SetPositions(ctx, q)
    names = [c.name for c in scenario.contacts]
    soles = {n: plant.GetBodyByName(cp.contacts[n].body) for n in names}
    dt = plant.time_step()
    steps = int(round(duration / dt))
    out = {n: {k: np.zeros((steps + 1, 3)) for k in ("e", "rate", "load", "slip")} for n in names}
    sim.Initialize()
    start = {}
    for k in range(steps + 1):
        if k > 0:
            sim.AdvanceTo(k * dt)
        for n in names:
            R_WS = cp.contacts[n].X_WC.rotation().matrix()
            X_s = soles[n].EvalPoseInWorld(ctx)
            X_p = pads.pads[n].EvalPoseInWorld(ctx)
            if k == 0:
                start[n] = (X_s, X_p)
            V = soles[n].EvalSpatialVelocityInWorld(ctx)
            d = R_WS.T @ (X_s.translation() - start[n][0].translation())
            yaw = _yaw(R_WS.T @ X_s.rotation().matrix()) - _yaw(R_WS.T @ start[n][0].rotation().matrix())
            dp = R_WS.T @ (X_p.translation() - start[n][1].translation())
            yaw_p = _yaw(R_WS.T @ X_p.rotation().matrix()) - _yaw(R_WS.T @ start[n][1].rotation().matrix())
            w = contact_wrench(plant, ctx, cp.contacts[n], pads.pads[n])  # pad frame, about its origin
            r = out[n]
            r["e"][k] = np.asarray(offset) - [d[0], d[1], yaw]
            r["rate"][k] = -np.array([*(R_WS.T @ V.translational())[:2], (R_WS.T @ V.rotational())[2]])
            r["load"][k] = [w[0], w[1], w[5]]
            r["slip"][k] = [dp[0], dp[1], yaw_p]
    return out


def measure_shear_stiffness(scenario: Scenario, springs: dict[str, ShearSpring] | None = None,
                            pad: PadConfig | None = None, duration: float = 0.3,
                            offset: float = 1e-3, offset_yaw: float = 0.01) -> dict:
    """Tangential stiffness and damping of each contact, fitted in the SAP plant.

    The rigid robot (all its joints locked) stands at rest on the scenario's
    contacts with pads pre-deflected by `offset` along x (one run), along y (another)
    or by `offset_yaw` about the normal (a third), then moves under the springs. Per
    contact and step k, the sampled contact results belong to the step x_{k−1} → x_k,
    whose SAP PD impulse is k·(q_{k−1} + δt·q̇_k) + d·q̇_k (d = c − k·δt,
    `ShearSpring.gains`), so the environment's force on the pad is fitted as

        F_k = k·e_{k−1} + c·ė_k,   M_z,k = k_yaw·θ_{k−1} + c_yaw·θ̇_k,

    where e and θ are the deflection the sole's motion gives a pad that sticks:
    the offset minus the sole's (contact frame's) displacement from its start, in the
    support frame. Forces are taken along the springs (pad frame), so that the normal
    force's projection when the foot pitches does not enter. Whatever friction lets
    the pad creep is reported as `pad_slip_max`. Targets: Table I's K_f,p, K_f,d
    (x, y) and K_t,p, K_t,d (yaw), as given to `add_shear_pads`.

    Returns per contact {requested, measured} with k_x, c_x, k_y, c_y, k_yaw, c_yaw,
    `pad_slip_max` (x, y in m, yaw in rad) and the deflection `range` of each run.
    """
    cp, pads = make_shear_contact_plant(scenario, springs=springs, pad=pad)
    q0 = initial_posture(scenario, scenario.robot.load().make_controller_plant()).q
    runs = {
        "x": _tangential_release(scenario, cp, pads, q0, (offset, 0.0, 0.0), duration),
        "y": _tangential_release(scenario, cp, pads, q0, (0.0, offset, 0.0), duration),
        "yaw": _tangential_release(scenario, cp, pads, q0, (0.0, 0.0, offset_yaw), duration),
    }

    def fit(r, axis):
        A = np.column_stack([r["e"][:-1, axis], r["rate"][1:, axis]])
        (k, c), *_ = np.linalg.lstsq(A, r["load"][1:, axis], rcond=None)
        return float(k), float(c)

    out = {}
    for c in scenario.contacts:
        n = c.name
        s = pads.springs[n]
        meas = {}
        for axis, i in (("x", 0), ("y", 1), ("yaw", 2)):
            meas[f"k_{axis}"], meas[f"c_{axis}"] = fit(runs[axis][n], i)
        slip = np.max([np.abs(runs[a][n]["slip"]).max(axis=0) for a in runs], axis=0)
        out[n] = {
            "requested": {"k_x": s.k_xy, "c_x": s.c_xy, "k_y": s.k_xy, "c_y": s.c_xy,
                          "k_yaw": s.k_yaw, "c_yaw": s.c_yaw},
            "measured": meas,
            "pad_slip_max": slip.tolist(),
            "range": {a: [float(runs[a][n]["e"][:, i].min()), float(runs[a][n]["e"][:, i].max())]
                      for a, i in (("x", 0), ("y", 1), ("yaw", 2))},
        }
    return out
