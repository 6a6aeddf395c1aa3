"""Value checks of every scenario field (`validate`), and of the command-line values.

`validate(scenario, label)` runs after the schema check and Drake's typed loader
(`loading`: types and finiteness): first the values types alone cannot express
(a known robot preset, positive times and gains, known names, layouts and models,
contacts on known supports, the constrained BFC's block,
`constrained.validate_constraint_qp`), then
`check_values`: the length and range of every stabilizer field (the `baseline` block
included), the QP, torque, estimation and initial fields, the run name (a safe file
name), push bodies (the robot's links, read from its model file), each contact
against its support: on its surface (within `SURFACE_TOLERANCE`), inside its extent
and with its normal, the stance against the robot's reach (`_check_reach`), and the
work a run costs (plant steps, supports, pushes). Each failure calls
`err(field, message)`, which raises a `ScenarioError`.

Also the command-line values (`check_cli_number`, `check_out_dir`, `check_out_file`).
A design failure at build time is mapped to its fields by `design_errors`.
"""

import dataclasses as dc
import functools
import math
import re
import xml.etree.ElementTree as ET

import numpy as np

from bfc_drake.bfc.friction_split import SPLITS
from bfc_drake.bfc.internal_forces import INFEASIBLE_FALLBACKS, INTERNAL_FORCE_MODES
from bfc_drake.config.constrained import ConstraintQpConfig, validate_constraint_qp
from bfc_drake.config.errors import ScenarioError
from bfc_drake.config.horizon import HorizonQpConfig, validate_horizon_qp
from bfc_drake.config.motion import validate_motion
from bfc_drake.config.schema import (
    CONTROLLER_MODELS,
    FRICTION_MODELS,
    LAYOUTS,
    SUPPORT_KINDS,
    BalanceForceConfig,
    ConstrainedBalanceForceConfig,
    FeetDampingConfig,
    HoldConfig,
    HorizonBalanceForceConfig,
    Scenario,
)
from bfc_drake.resources import MODELS_DIR

SURFACE_TOLERANCE = 0.005  # m: a contact this far off its support's surface is refused
EXTENT_TOLERANCE = 0.005  # m: beyond the edge of the support
NORMAL_TOLERANCE_DEG = 2.0  # contact z axis against the support's outward normal
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")
GAINS_MODES = ("explicit", "pole_placement")
MAX_DURATION = 3600.0  # s of simulated time (about three hours of wall time)
# Plant steps of one run (duration / time_step): 3600 s at the 1 ms step of every shipped
# scenario; a step of (a) costs about 1 ms of wall time, so about an hour. Without it the
# 1e-5 s step would allow 3.6e8 steps (about four days).
MAX_PLANT_STEPS = 3_600_000
# Supports: each is a body of the plant with collision geometry; the stances use at most
# three. Pushes: each is looked at in every plant step and drawn on every plot; the
# paper's scenarios have at most two.
MAX_SUPPORTS = 16
MAX_PUSHES = 100
# m: the IK places contacts within 1e-5 m and the CoM within 1e-4 m of their targets;
# a stance beyond the robot's `reach.kinematic_reach` by more than this has no posture.
REACH_SLACK = 1e-3


@functools.cache
def robot_bodies(robot) -> tuple[str, ...]:
    """The link names of `robot` (a `robot.record.Robot`): the bodies a push may act on,
    from its model file."""
    return robot.link_names()


@functools.cache
def robot_model_problem(robot) -> str:
    """What in `robot`'s record its model does not have (its base body, a contact's
    link or the limb of its plate, an installed package), or '' (a preset is checked once
    per process)."""
    from bfc_drake.robot.record import ModelPackageNotInstalled  # noqa: PLC0415 - needs Drake: only when used

    try:
        links = robot_bodies(robot)
    except ModelPackageNotInstalled as e:
        return str(e)
    model = model_label(robot)
    if robot.base_body not in links:
        return f"base_body '{robot.base_body}' is not a link of {model}"
    for spec in robot.contacts.values():
        link, role = (spec.limb, "limb") if spec.limb else (spec.body, "body")
        if link not in links or (spec.limb and link in {c.body for c in robot.plate_contacts()}):
            return f"contact {spec.name}'s {role} '{link}' is not a link of {model}"
    return ""


@functools.cache
def robot_file_problems(robot) -> tuple[tuple[str, str], ...]:
    """(field, problem) pairs of a robot file (`RobotConfig.file`), the first of each kind,
    before any simulation: the model file or a package missing, a contact face of size
    ≤ 0, a base body, a contact's body or its plate's limb that is not a link of the model,
    a base body that is not floating, a posture seed joint the model does not have, a model
    with no revolute joint. Empty for a sound file."""
    from pydrake.multibody.parsing import PackageMap  # noqa: PLC0415 - needs Drake: only when used

    try:
        robot.add_packages(PackageMap.MakeEmpty())
        path = robot.model_path()
    except (ValueError, RuntimeError) as e:  # a package not found
        return (("model", str(e).splitlines()[0]),)
    if not path.is_file():
        return (("model", f"the model file {path} does not exist"),)
    for spec in robot.contacts.values():
        if len(spec.size) != 2 or not all(math.isfinite(v) and v > 0 for v in spec.size):
            return ((f"contacts[{spec.name}].size", f"must be two lengths > 0 (m), got {list(spec.size)}"),)
    if not robot.contacts:
        return (("contacts", "the robot has no contact"),)
    links = robot_bodies(robot)
    if robot.base_body not in links:
        return (("base_body", f"'{robot.base_body}' is not a link of {path.name}"),)
    for spec in robot.contacts.values():
        link, role = (spec.limb, "limb") if spec.limb else (spec.body, "body")
        if link not in links or (spec.limb and link in {c.body for c in robot.plate_contacts()}):
            return ((f"contacts[{spec.name}].{role}", f"'{link}' is not a link of {path.name}"),)
    try:
        plant = robot.make_controller_plant()
    except (RuntimeError, ValueError) as e:  # Drake's parser: a package, a mesh, a joint it refuses
        return (("model", f"Drake cannot load {path.name}: {str(e).splitlines()[0]}"),)
    if not plant.GetBodyByName(robot.base_body).is_floating_base_body():
        return (("base_body", f"'{robot.base_body}' is not the model's floating base (it hangs from "
                              "a joint)"),)
    joints = [plant.get_joint(i) for i in plant.GetJointIndices()]
    if not any(j.type_name() == "revolute" for j in joints):
        return (("model", f"{path.name} has no revolute joint: nothing to actuate"),)
    names = {j.name() for j in joints}
    for joint in robot.seed_angles(reaching=tuple(robot.side_prefixes)):
        if joint not in names:
            return (("posture_seed", f"joint '{joint}' is not a joint of {path.name}"),)
    return ()


def model_label(robot) -> str:
    """The robot's model file as the messages name it: relative to the package data
    (`models/humanoid.sdf`), else its URL."""
    path = robot.model_path()
    if path.is_relative_to(MODELS_DIR.parent):
        return str(path.relative_to(MODELS_DIR.parent))
    return robot.model_url


@functools.cache
def support_half_extents(kind: str) -> tuple[float, float]:
    """(x, y) half sizes of a support's top surface, from its first collision box."""
    root = ET.parse(MODELS_DIR / "environment" / f"{kind}.sdf").getroot()
    size = next(root.iter("collision")).find("geometry/box/size").text.split()
    return float(size[0]) / 2, float(size[1]) / 2


def _rotation(rpy_deg) -> np.ndarray:
    """R = Rz(y) Ry(p) Rx(r), Drake's RollPitchYaw convention."""
    r, p, y = np.radians(rpy_deg)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def validate(s: Scenario, label: str = "<scenario>") -> None:
    """Value checks that types alone cannot express."""

    def err(field, msg):
        raise ScenarioError(f"{label}: field '{field}': {msg}")

    def positive(field, v, strict=True):
        if not math.isfinite(v) or (v <= 0 if strict else v < 0):
            err(field, f"must be {'positive' if strict else 'non-negative'}, got {v}")

    from bfc_drake.robot.presets import preset_names  # noqa: PLC0415 - needs Drake: only when used

    if s.robot.file:
        try:
            robot = s.robot.load()
        except ValueError as e:
            err("robot.file", str(e))
        for field, problem in robot_file_problems(robot):
            err(f"robot.{field}", f"{s.robot.file}: {problem}")
    else:
        if s.robot.preset not in preset_names():
            err("robot.preset", f"unknown robot preset '{s.robot.preset}', allowed: {list(preset_names())} "
                "(the files of bfc_drake/robots/)")
        robot = s.robot.load()
        problem = robot_model_problem(robot)
        if problem:
            err("robot.preset",
                f"preset '{s.robot.preset}' (bfc_drake/robots/{s.robot.preset}.yaml): {problem}")
    positive("duration", s.duration)
    positive("time_step", s.time_step)
    positive("control_period", s.control_period)
    ratio = s.control_period / s.time_step
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        err("control_period", f"must be a multiple of time_step ({s.time_step})")
    if s.controller_model not in CONTROLLER_MODELS:
        err("controller_model",
            f"unknown model '{s.controller_model}', allowed: {list(CONTROLLER_MODELS)}")
    if s.contact_layout not in LAYOUTS:
        err("contact_layout", f"unknown layout '{s.contact_layout}', allowed: {list(LAYOUTS)}")
    if s.contact_surface_representation not in ("polygon", "triangle"):
        err("contact_surface_representation", "must be 'polygon' or 'triangle'")
    if s.plant.friction_model not in FRICTION_MODELS:
        err("plant.friction_model",
            f"unknown model '{s.plant.friction_model}', allowed: {list(FRICTION_MODELS)}")
    if s.plant.stiction_tolerance is not None:
        if s.plant.friction_model != "regularized":
            err("plant.stiction_tolerance", f"applies to the 'regularized' model only, not to "
                f"'{s.plant.friction_model}'")
        positive("plant.stiction_tolerance", s.plant.stiction_tolerance)
    names = [c.name for c in s.contacts]
    if not s.contacts:
        err("contacts", "at least one contact is needed")
    supports = {}
    for i, sup in enumerate(s.supports):
        if sup.kind not in SUPPORT_KINDS:
            err(f"supports[{i}].kind", f"unknown kind '{sup.kind}', allowed: {list(SUPPORT_KINDS)}")
        if sup.name in supports:
            err(f"supports[{i}].name", f"duplicate support name '{sup.name}'")
        _vec(err, f"supports[{i}].position", sup.position)
        _vec(err, f"supports[{i}].rpy_deg", sup.rpy_deg)
        supports[sup.name] = sup
    for i, c in enumerate(s.contacts):
        f = f"contacts[{i}]"
        if c.name not in robot.contacts:
            err(f"{f}.name", f"unknown contact '{c.name}', allowed: {list(robot.contacts)}")
        if c.name in names[:i]:
            err(f"{f}.name", f"contact '{c.name}' appears twice (also contacts[{names.index(c.name)}])")
        if c.support not in supports:
            err(f"{f}.support", f"no support named '{c.support}' (have {sorted(supports)})")
        _vec(err, f"{f}.position", c.position)
        _vec(err, f"{f}.rpy_deg", c.rpy_deg)
        positive(f"{f}.stiffness", c.stiffness)
        positive(f"{f}.damping", c.damping)
        positive(f"{f}.friction", c.friction)
        if c.damping / c.stiffness <= s.time_step:
            err(f"{f}.damping", f"needs damping/stiffness > time_step ({s.time_step} s): SAP adds "
                "k·time_step of damping by itself")
    me = s.model_error
    for field in ("stiffness", "damping", "rotational_stiffness", "rotational_damping"):
        v = getattr(me, field)
        if v is not None and not (-1.0 < v < 1.0):
            err(f"model_error.{field}", f"must lie in (-1, 1), got {v}")
    for i, push in enumerate(s.pushes):
        _vec(err, f"pushes[{i}].force", push.force)
        positive(f"pushes[{i}].start", push.start, strict=False)
        positive(f"pushes[{i}].duration", push.duration)
    positive("sensor_noise.force_std", s.sensor_noise.force_std, strict=False)
    positive("sensor_noise.torque_std", s.sensor_noise.torque_std, strict=False)
    if s.sensor_noise.seed < 0:
        err("sensor_noise.seed", "must be non-negative")
    _vec(err, "estimation.base_rpy_bias_deg", s.estimation.base_rpy_bias_deg)
    _vec(err, "initial.com", s.initial.com)
    _vec(err, "initial.base_rpy_deg", s.initial.base_rpy_deg)
    positive("torque.passivity_lambda", s.torque.passivity_lambda, strict=False)
    fc = s.internal_forces
    if s.split not in SPLITS:
        err("split", f"unknown split '{s.split}', allowed: {list(SPLITS)}")
    if fc.mode not in INTERNAL_FORCE_MODES:
        err("internal_forces.mode", f"unknown mode '{fc.mode}', allowed: {list(INTERNAL_FORCE_MODES)}")
    if fc.infeasible_fallback not in INFEASIBLE_FALLBACKS:
        err("internal_forces.infeasible_fallback", f"unknown fallback '{fc.infeasible_fallback}', allowed: "
            f"{list(INFEASIBLE_FALLBACKS)}")
    if not 0.0 <= fc.friction_margin < 1.0:
        err("internal_forces.friction_margin", f"must lie in [0, 1), got {fc.friction_margin}")
    if not 0.0 <= fc.cop_margin < 0.05:
        err("internal_forces.cop_margin", f"must lie in [0, 0.05) m (the palm's half-length is "
            f"0.0525 m), got {fc.cop_margin}")
    if fc.split_cop_margin is not None and not 0.0 <= fc.split_cop_margin < 0.05:
        err("internal_forces.split_cop_margin", f"must lie in [0, 0.05) m (the palm's half-length is "
            f"0.0525 m) or be null, got {fc.split_cop_margin}")
    for field in ("min_normal_force", "integral_gain", "integral_limit", "soft_limits"):
        positive(f"internal_forces.{field}", getattr(fc, field), strict=False)
    positive("monitor.com_height_min", s.monitor.com_height_min, strict=False)
    positive("monitor.com_error_max", s.monitor.com_error_max)
    for field in ("contact_weight", "posture_weight", "posture_kp", "posture_kd", "regularization"):
        positive(f"qp.{field}", getattr(s.qp, field), strict=False)
    positive("qp.max_joint_acceleration", s.qp.max_joint_acceleration)
    _validate_hinge(s.qp, s.torque, positive, err)
    _validate_stabilizer(s, err)
    check_values(s, err)
    if s.motion is not None:
        _check_motion_controller(s, err)
        validate_motion(s, err, _rotation)


def _check_motion_controller(s: Scenario, err) -> None:
    """A moving reference is followed by the paper's BFC (with either internal-force mode) or
    by the MPC BFC."""
    st = s.stabilizer
    if type(st) is HorizonBalanceForceConfig:
        if st.reference_inside_constraints:
            err("stabilizer.reference_inside_constraints", "along a motion the reference is the "
                "motion's (its wrenches checked against the contacts' limits at build): set it to false")
        return
    if type(st) is not BalanceForceConfig:
        err("motion", f"a moving reference is followed by the balance-force controller "
            f"(stabilizer: !BalanceForceConfig) or its MPC (!HorizonBalanceForceConfig) only, not by "
            f"!{type(st).__name__}: the constrained BFC is designed around one static equilibrium, "
            "the feet-damping baseline's DCM reference is static")


def _validate_stabilizer(s: Scenario, err) -> None:
    st = s.stabilizer
    for field in dc.fields(st):
        v = getattr(st, field.name)
        if isinstance(v, float) and v < 0 and field.name.startswith(("k", "q", "w")):
            err(f"stabilizer.{field.name}", f"must be non-negative, got {v}")
    specs = s.robot.load().specs([c.name for c in s.contacts])
    if isinstance(st, ConstraintQpConfig):
        validate_constraint_qp(st, specs, s.control_period, err)
    if isinstance(st, HorizonQpConfig):
        validate_horizon_qp(st, specs, s.control_period, err)


def _vec(err, field, v):
    if len(v) != 3:
        err(field, f"expected 3 numbers, got {len(v)}")


def check_values(s: Scenario, err) -> None:
    """Every check `validate` does not do itself; `err(field, msg)` raises."""
    check_name(s.name, err)
    if s.time_step > 0.1:
        err("time_step", f"must be at most 0.1 s, got {s.time_step}")
    if s.time_step < 1e-5:
        err("time_step", f"must be at least 1e-5 s, got {s.time_step}")
    if s.control_period > 0.1:
        err("control_period", f"must be at most 0.1 s, got {s.control_period}")
    if s.duration > MAX_DURATION:
        err("duration", f"must be at most {MAX_DURATION:g} s, got {s.duration}")
    if s.duration < s.time_step:
        err("duration", f"must be at least one time_step ({s.time_step} s), got {s.duration}")
    steps = s.duration / s.time_step
    if steps > MAX_PLANT_STEPS * (1 + 1e-9):
        err("duration", f"must be at most {MAX_PLANT_STEPS:g} plant steps ({MAX_PLANT_STEPS * s.time_step:g} "
            f"s at time_step {s.time_step:g} s), got {s.duration} s ({steps:.3g} steps)")
    if len(s.supports) > MAX_SUPPORTS:
        err("supports", f"at most {MAX_SUPPORTS} supports (each is a body of the plant), got "
            f"{len(s.supports)}")
    if len(s.pushes) > MAX_PUSHES:
        err("pushes", f"at most {MAX_PUSHES} pushes (each is looked at in every plant step), got "
            f"{len(s.pushes)}")
    for i, sup in enumerate(s.supports):
        if not sup.name.strip():
            err(f"supports[{i}].name", "must not be empty")
        _each(err, f"supports[{i}].rpy_deg", sup.rpy_deg, -360, 360)
    for i, c in enumerate(s.contacts):
        _each(err, f"contacts[{i}].rpy_deg", c.rpy_deg, -360, 360)
    _check_contacts_on_supports(s, err)
    _check_reach(s, err)
    _check_split(s, err)
    bodies = robot_bodies(s.robot.load())
    for i, p in enumerate(s.pushes):
        if p.body not in bodies:
            err(f"pushes[{i}].body", f"unknown body '{p.body}'; valid bodies: {', '.join(bodies)}")
    for field in ("base_rpy_bias_deg",):
        _each(err, f"estimation.{field}", getattr(s.estimation, field), -180, 180)
    _each(err, "initial.base_rpy_deg", s.initial.base_rpy_deg, -180, 180)
    if s.initial.com[2] <= 0:
        err("initial.com[2]", f"must be above the floor (positive), got {s.initial.com[2]}")
    for field in ("com_weight", "wrench_weight", "base_weight", "base_kp", "base_kd",
                  "min_normal_force"):
        _nonneg(err, f"qp.{field}", getattr(s.qp, field))
    _nonneg(err, "torque.reference_leak", s.torque.reference_leak)
    _check_stabilizer(s.stabilizer, "stabilizer", s, err)
    _check_feet_damping(s.baseline, "baseline", s, err)


def check_name(name: str, err) -> None:
    if not NAME_PATTERN.fullmatch(name) or ".." in name:
        shown = name if len(name) <= 40 else name[:40] + "..."
        err("name", f"must be a safe file name (letters, digits, '_', '-', '.'; starting with a "
            f"letter or digit; at most 100 characters; no '..'), got {shown!r} ({len(name)} characters)")


def _check_contacts_on_supports(s: Scenario, err) -> None:
    supports = {sup.name: sup for sup in s.supports}
    for i, c in enumerate(s.contacts):
        sup = supports[c.support]
        R = _rotation(sup.rpy_deg)
        p = R.T @ (np.asarray(c.position, float) - np.asarray(sup.position, float))
        if abs(p[2]) > SURFACE_TOLERANCE:
            err(f"contacts[{i}].position", f"{1000 * p[2]:+.1f} mm off the surface of support "
                f"'{sup.name}' (tolerance {1000 * SURFACE_TOLERANCE:.0f} mm)")
        hx, hy = support_half_extents(sup.kind)
        if abs(p[0]) > hx + EXTENT_TOLERANCE or abs(p[1]) > hy + EXTENT_TOLERANCE:
            err(f"contacts[{i}].position", f"outside support '{sup.name}': at ({p[0]:.3f}, "
                f"{p[1]:.3f}) m in its frame, the {sup.kind} spans ±{hx:g} × ±{hy:g} m")
        n_c = _rotation(c.rpy_deg)[:, 2]
        angle = math.degrees(math.acos(float(np.clip(n_c @ R[:, 2], -1.0, 1.0))))
        if angle > NORMAL_TOLERANCE_DEG:
            err(f"contacts[{i}].rpy_deg", f"the contact normal is {angle:.1f}° from the outward "
                f"normal of support '{sup.name}' (tolerance {NORMAL_TOLERANCE_DEG:g}°)")


def _check_reach(s: Scenario, err) -> None:
    """Refuse a stance no posture can take, before the inverse kinematics tries.

    The bounds are the robot's `reach.kinematic_reach` (from the model, valid in every
    configuration), with `REACH_SLACK` for the IK's tolerances: two contact frames
    farther apart than the tree path between them (`contacts[j].position`), a CoM target
    farther from a contact frame than its mass-weighted path to every body's CoM
    (`initial.com`), and, with the preload, a contact pressed by its static deflection
    (the least-norm static normal force over its stiffness, as `plant.posture.initial_posture`
    places its target) beyond either bound (`contacts[i].stiffness`).
    """
    from bfc_drake.robot.contact_model import static_normal_forces  # noqa: PLC0415 - numpy only
    from bfc_drake.robot.reach import kinematic_reach  # noqa: PLC0415 - needs Drake: only when used

    robot = s.robot.load()
    reach = kinematic_reach(robot)
    model = model_label(robot)
    names = [c.name for c in s.contacts]
    order = {name: k for k, name in enumerate(reach.com)}
    p = [np.asarray(c.position, float) for c in s.contacts]
    n = [_rotation(c.rpy_deg)[:, 2] for c in s.contacts]
    com = np.asarray(s.initial.com, float)

    def pair_reach(i, j):
        a, b = sorted((names[i], names[j]), key=order.get)
        return reach.contacts[(a, b)]

    def dist(a, b):
        with np.errstate(all="ignore"):  # 1e308 is finite; its square is not
            return float(np.linalg.norm(a - b))

    for j in range(len(p)):
        for i in range(j):
            d = dist(p[j], p[i])
            if d > pair_reach(i, j) + REACH_SLACK:
                err(f"contacts[{j}].position", f"contact {names[j]} is {d:.3f} m from {names[i]} "
                    f"(contacts[{i}]), beyond the {pair_reach(i, j):.3f} m the limbs reach between them "
                    f"(the kinematic chain from one contact frame to the other, {model})")
    for i in range(len(p)):
        d = dist(com, p[i])
        if d > reach.com[names[i]] + REACH_SLACK:
            err("initial.com", f"the CoM target {list(s.initial.com)} is {d:.3f} m from contact "
                f"{names[i]} (contacts[{i}]), beyond the {reach.com[names[i]]:.3f} m the robot reaches "
                "from it (the mass-weighted length of the chains from that contact frame to every "
                f"body's CoM, {model})")
    if not s.initial.preload:
        return
    with np.errstate(all="ignore"):  # a tiny stiffness: an infinite deflection is refused below
        f = static_normal_forces(reach.mass, com, p, n)
        depth = [max(float(f[i]), 0.0) / s.contacts[i].stiffness for i in range(len(p))]
        target = [p[i] - depth[i] * n[i] for i in range(len(p))]
        for i in range(len(p)):
            why = None
            if not np.linalg.norm(com - target[i]) <= reach.com[names[i]] + REACH_SLACK:
                why = f"beyond the {reach.com[names[i]]:.3f} m its limb reaches from the CoM target"
            for j in range(len(p)):
                if (why is None and j != i and depth[i] >= depth[j]
                        and not np.linalg.norm(target[j] - target[i]) <= pair_reach(i, j) + REACH_SLACK):
                    why = (f"beyond the {pair_reach(i, j):.3f} m the limbs reach from {names[j]}'s "
                           f"(contacts[{j}])")
            if why is not None:
                err(f"contacts[{i}].stiffness", f"too soft to carry the robot: its static deflection "
                    f"under the robot's weight, {f[i]:.1f} N / {s.contacts[i].stiffness:g} N/m = "
                    f"{depth[i]:.3g} m, puts contact {names[i]}'s target {why}")


MAX_SPLIT_WEIGHT = 1.0e8  # the ratio of two weights sets the split; beyond this, conditioning


def _check_split_weights(s: Scenario, err) -> None:
    """`split_weights`: six positive weights, used by the BFC's least_norm split only."""
    w = s.split_weights
    if len(w) != 6:
        err("split_weights", f"must have 6 entries (f_x, f_y, f_z, tau_x, tau_y, tau_z), got {len(w)}")
    for i, v in enumerate(w):
        if not 0.0 < v <= MAX_SPLIT_WEIGHT:
            err(f"split_weights[{i}]", f"must lie in (0, {MAX_SPLIT_WEIGHT:g}], got {v}")
    default = [1.0e4, 1.0e4, 1.0, 1.0, 1.0, 1.0]
    # The MPC designs its feedback and x* with its BFC block, and splits as the BFC does.
    takes = type(s.stabilizer) in (BalanceForceConfig, HorizonBalanceForceConfig)
    if list(w) != default and (s.split != "least_norm" or not takes):
        err("split_weights", "applies to the least_norm split of the balance-force controller "
            "(stabilizer: !BalanceForceConfig or !HorizonBalanceForceConfig; split: least_norm) only")


def _validate_hinge(qp, torque, positive, err) -> None:
    """The hinge task's fields (`systems/hinge_contact.py`): off at hinge_load_high = 0;
    on, its two load and two edge thresholds ordered; the torque layer's friction limit
    uses the task's blend."""
    positive("torque.hinge_friction", torque.hinge_friction, strict=False)
    if torque.hinge_friction > 0.0 and qp.hinge_load_high <= 0.0:
        err("torque.hinge_friction", "needs the hinge task's blend: set qp.hinge_load_high > 0")
    for field in ("hinge_load_high", "hinge_load_low", "hinge_damping", "hinge_roll_weight"):
        positive(f"qp.{field}", getattr(qp, field), strict=False)
    if qp.hinge_load_high > 0.0 and not qp.hinge_load_low < qp.hinge_load_high:
        err("qp.hinge_load_low", f"must be below qp.hinge_load_high ({qp.hinge_load_high}), "
            f"got {qp.hinge_load_low}")
    if not 0.0 <= qp.hinge_edge_low < qp.hinge_edge_high <= 1.0:
        err("qp.hinge_edge_high", f"need 0 <= qp.hinge_edge_low < qp.hinge_edge_high <= 1, got "
            f"{qp.hinge_edge_low}, {qp.hinge_edge_high}")


def _check_split_cop_margin(s: Scenario, err) -> None:
    """`internal_forces.split_cop_margin`: the margin of the min_friction split's CoP regions;
    the least_norm split has no CoP regions, so a margin set beside it would be ignored."""
    if s.internal_forces.split_cop_margin is not None and s.split != "min_friction":
        err("internal_forces.split_cop_margin", f"applies to the min_friction split only (the margin of its "
            f"CoP regions; the {s.split} split has none), got {s.internal_forces.split_cop_margin:g} with "
            f"split: {s.split}; leave it null or set split: min_friction")


def _check_split_load(s: Scenario, err) -> None:
    """`split_load`: each field in its range; it weighs the least_norm split only."""
    lw = s.split_load
    for name, what in lw.problems():
        err(f"split_load.{name}", what)
    if lw.active and s.split != "least_norm":
        err("split_load", f"weighs the least_norm split; got split: {s.split} (set threshold: 0 and "
            "friction_margin: 0, or split: least_norm)")


def _check_split(s: Scenario, err) -> None:
    """With `split: min_friction`, refuse a stance that has no such split at rest (the
    preload, x* and the regulator need it), naming the limits that decide it."""
    _check_split_weights(s, err)
    _check_split_cop_margin(s, err)
    _check_split_load(s, err)
    if s.split != "min_friction":
        return
    from bfc_drake.bfc.errors import InfeasibleWrenchError  # noqa: PLC0415
    from bfc_drake.bfc.friction_split import UnboundedSqueezeError, min_friction_wrenches  # noqa: PLC0415
    from bfc_drake.robot.reach import kinematic_reach  # noqa: PLC0415 - needs Drake

    robot = s.robot.load()
    fc = s.internal_forces
    try:
        min_friction_wrenches(
            kinematic_reach(robot).mass, s.initial.com, [c.position for c in s.contacts],
            [_rotation(c.rpy_deg) for c in s.contacts], [c.friction for c in s.contacts],
            [robot.contacts[c.name].half_size for c in s.contacts], cop_margin=fc.split_region_margin,
            min_normal_force=fc.min_normal_force)
    except (InfeasibleWrenchError, UnboundedSqueezeError) as e:
        which = " (its default)" if fc.split_cop_margin is None else ""
        err("split", f"min_friction: no split holds the robot at initial.com within the contacts' "
            f"CoP regions (shrunk by internal_forces.split_cop_margin = {fc.split_region_margin:g} m{which}) "
            f"with f_z ≥ "
            f"internal_forces.min_normal_force = {fc.min_normal_force:g} N ({e})")


def _check_stabilizer(st, prefix: str, s: Scenario, err) -> None:
    if isinstance(st, HoldConfig):
        for f in dc.fields(st):
            _nonneg(err, f"{prefix}.{f.name}", getattr(st, f.name))
    elif isinstance(st, BalanceForceConfig):
        # The LQR (eq. 22): Q ⪰ 0 and P ≻ 0. The contacts' deflections are double
        # integrators seen only through their own position and orientation weights:
        # with q_contact[0] or [1] = 0 the closed loop keeps poles at 0.
        _length(err, f"{prefix}.q_com", st.q_com, 4)
        _length(err, f"{prefix}.q_contact", st.q_contact, 4)
        for k, v in enumerate(st.q_com):
            _nonneg(err, f"{prefix}.q_com[{k}]", v)
        for k, v in enumerate(st.q_contact):
            if k < 2 and v <= 0:
                err(f"{prefix}.q_contact[{k}]", f"must be positive (the contact's "
                    f"{'position' if k == 0 else 'orientation'} weight makes its deflection "
                    f"observable to the LQR), got {v}")
            _nonneg(err, f"{prefix}.q_contact[{k}]", v)
        if st.p_contact <= 0:
            err(f"{prefix}.p_contact", f"must be positive (P = p_contact·I must be positive "
                f"definite), got {st.p_contact}")
        for name in ("w_f", "w_t"):
            v = getattr(st, name)
            _length(err, f"{prefix}.{name}", v, 3)
            _each(err, f"{prefix}.{name}", v, 0.0, 1.0)
        r = st.tangential_stiffness_ratio
        if r <= 0:
            err(f"{prefix}.tangential_stiffness_ratio", f"must be positive, got {r}")
        if not 1e-3 <= r <= 1e3:  # the model's tangential stiffness must stay invertible
            err(f"{prefix}.tangential_stiffness_ratio", f"must lie in [1e-3, 1e3], got {r}")
    elif isinstance(st, FeetDampingConfig):
        _check_feet_damping(st, prefix, s, err)
    elif isinstance(st, (ConstrainedBalanceForceConfig, HorizonBalanceForceConfig)):
        _check_stabilizer(st.bfc, f"{prefix}.bfc", s, err)  # its own fields: config.constrained, .horizon


def _check_feet_damping(st: FeetDampingConfig, prefix: str, s: Scenario, err) -> None:
    if st.gains_mode not in GAINS_MODES:
        err(f"{prefix}.gains_mode", f"unknown mode '{st.gains_mode}', allowed: {list(GAINS_MODES)}")
    for name in ("k_p", "k_i", "k_d", "k_cdot", "integral_saturation", "kp_z", "kd_z",
                 "max_angular_velocity", "max_linear_velocity", "A_dfz", "D_dfz", "f_vdc",
                 "min_normal_force", "w_net", "w_ankle", "w_pressure", "contact_task_stiffness",
                 "contact_task_damping"):
        _nonneg(err, f"{prefix}.{name}", getattr(st, name))
    for name in ("alpha", "beta", "gamma"):
        v = getattr(st, name)
        if v >= 0:
            err(f"{prefix}.{name}", f"must be negative (a closed-loop pole, rad/s), got {v}")
    for name in ("T_i", "T_d"):
        v = getattr(st, name)
        if v <= 0:
            err(f"{prefix}.{name}", f"must be positive (a time constant, s), got {v}")
    if st.zmp_height >= s.initial.com[2]:
        err(f"{prefix}.zmp_height", f"must lie below the CoM (initial.com[2] = "
            f"{s.initial.com[2]}), got {st.zmp_height}")
    _length(err, f"{prefix}.A_cop", st.A_cop, 2)
    for k, v in enumerate(st.A_cop):
        if v <= 0:
            err(f"{prefix}.A_cop[{k}]", f"must be positive (without foot damping the CoP is not "
                f"controlled), got {v}")
    if not 0.0 <= st.vel_filter_gain < 1.0:
        err(f"{prefix}.vel_filter_gain", f"must lie in [0, 1), got {st.vel_filter_gain}")
    _length(err, f"{prefix}.com_task_stiffness", st.com_task_stiffness, 3)
    for k, v in enumerate(st.com_task_stiffness):
        _nonneg(err, f"{prefix}.com_task_stiffness[{k}]", v)
    if st.passivity_lambda is not None:
        _nonneg(err, f"{prefix}.passivity_lambda", st.passivity_lambda)


def _nonneg(err, field, v) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return
    if v < 0:
        err(field, f"must be non-negative, got {v}")


def _length(err, field, v, n) -> None:
    if len(v) != n:
        err(field, f"expected {n} entries, got {len(v)}")


def _each(err, field, values, lo, hi) -> None:
    for k, v in enumerate(values):
        if not lo <= v <= hi:
            err(f"{field}[{k}]", f"must lie in [{lo:g}, {hi:g}], got {v}")
