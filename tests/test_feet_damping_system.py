"""Tests of bfc_drake.systems.feet_damping (the feet damping baseline as a LeafSystem).

Synthetic inputs: two feet at (0.02, ±0.1, 0), CoM at (0.02, 0, 0.78), 77 kg, identity
orientations; hands on a table at z = 0.75 for the multi-contact cases.
"""

import math
import time

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from bfc_drake.baseline.dcm import pole_placement_gains
from bfc_drake.baseline.foot_damping import cop_torque_target, foot_force_difference
from bfc_drake.baseline.zmp_lag import zmp_lag_from_contact
from bfc_drake.math.constants import GRAVITY
from bfc_drake.math.wrenches import contact_wrench_cone
from bfc_drake.systems.feet_damping import FeetDampingConfig, FeetDampingStabilizer

MASS = 77.0
COM = np.array([0.02, 0.0, 0.78])
FEET = {"RF": [0.02, -0.1, 0.0], "LF": [0.02, 0.1, 0.0]}
HANDS = {"RH": [0.35, -0.25, 0.75], "LH": [0.35, 0.25, 0.75]}
SOLE = (0.115, 0.065, 0.7)
PALM = (0.0525, 0.0675, 0.7)
SPECS = {"RF": SOLE, "LF": SOLE, "RH": PALM, "LH": PALM}
KINDS = {"RF": "sole", "LF": "sole", "RH": "palm", "LH": "palm"}  # the humanoid's contacts
TABLE_I_A = {"RF": (3e4, 1e3, 400.0, 15.0), "LF": (3e4, 1e3, 400.0, 15.0)}
PERIOD = 1e-3
F_STATIC = MASS * GRAVITY / 2.0  # 377.685 N per foot
EYE = np.eye(3)

OUTPUTS = {
    "desired_contact_accelerations": 6,
    "desired_com_acceleration": 3,
    "desired_wrenches": 6,
    "log_zmp": 6,
    "log_dcm_error": 3,
}


def rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def com_state(c=COM, v=(0.0, 0.0, 0.0), R=EYE, w=(0.0, 0.0, 0.0)):
    return np.concatenate([c, v, np.asarray(R).ravel(), w])


def contact_states(positions, rotations=None, c=COM, R_base=EYE, w_base=(0.0, 0.0, 0.0),
                   v_com=(0.0, 0.0, 0.0)):
    """contact_states as sensors.StateEstimator builds them, for contacts at rest in world."""
    out = []
    w = np.asarray(w_base, dtype=float)
    for k, p in enumerate(positions):
        R_c = EYE if rotations is None else rotations[k]
        r = np.asarray(p) - c
        v_rel = R_base.T @ (-np.asarray(v_com) - np.cross(w, r))
        out += [R_base.T @ r, (R_base.T @ R_c).ravel(), v_rel, R_base.T @ (-w)]
    return np.concatenate(out)


def rot_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def make(names=("RF", "LF"), config=None, stiffness=None, period=PERIOD):
    return FeetDampingStabilizer(list(names), MASS, COM, {n: SPECS[n] for n in names},
                                 config or FeetDampingConfig(), period, contact_kinds=KINDS,
                                 contact_stiffness=stiffness)


def positions_of(names):
    table = {**FEET, **HANDS}
    return [table[n] for n in names]


def fix(system, context, com=None, contacts=None, wrenches=None):
    n = len(system.contact_names)
    if com is not None:
        system.GetInputPort("com_state").FixValue(context, com)
    if contacts is not None:
        system.GetInputPort("contact_states").FixValue(context, contacts)
    if wrenches is not None:
        system.GetInputPort("measured_wrenches").FixValue(context, np.asarray(wrenches).reshape(6 * n))


def outputs(system, context):
    return {name: system.GetOutputPort(name).Eval(context).copy() for name in OUTPUTS}


def static_wrenches(n_feet=2):
    return np.tile([0.0, 0.0, MASS * GRAVITY / n_feet, 0.0, 0.0, 0.0], n_feet)


def feet_context(system, com=None, wrenches=None, rotations=None, initialize=True):
    """A context with the feet (or all contacts) at their nominal world poses.

    The contacts are initialised (captured) at the nominal CoM, then ``com`` is applied
    with the contact states recomputed so the contacts stay put in world.
    """
    ctx = system.CreateDefaultContext()
    positions = positions_of(system.contact_names)
    fix(system, ctx, com_state(), contact_states(positions, rotations),
        static_wrenches() if wrenches is None else wrenches)
    if initialize:
        system.ExecuteInitializationEvents(ctx)
    if com is not None:
        fix(system, ctx, com=com, contacts=contact_states(positions, rotations, c=com[0:3]))
    return ctx


def cops(wrenches):
    W = np.asarray(wrenches).reshape(-1, 6)
    return np.column_stack([-W[:, 4] / W[:, 2], W[:, 3] / W[:, 2]])


# ---------------------------------------------------------------------------


def test_ports_and_sizes():
    for names in (("RF", "LF"), ("RF", "LF", "RH"), ("RF", "LF", "RH", "LH")):
        s = make(names)
        n = len(names)
        assert [s.get_input_port(i).get_name() for i in range(s.num_input_ports())] == [
            "com_state", "contact_states", "measured_wrenches"]
        assert [s.get_input_port(i).size() for i in range(3)] == [18, 18 * n, 6 * n]
        for name, size in OUTPUTS.items():
            per_contact = name in ("desired_contact_accelerations", "desired_wrenches")
            assert s.GetOutputPort(name).size() == (size * n if per_contact else size)
    with pytest.raises(ValueError, match="gains_mode"):
        make(config=FeetDampingConfig(gains_mode="bogus"))


@pytest.mark.parametrize("initialize", [False, True])
def test_equilibrium_outputs_are_static(initialize):
    s = make()
    ctx = feet_context(s, initialize=initialize)
    out = outputs(s, ctx)
    assert np.allclose(out["desired_contact_accelerations"], 0.0, atol=1e-9)
    assert np.allclose(out["desired_com_acceleration"], 0.0, atol=1e-9)
    W = out["desired_wrenches"].reshape(2, 6)
    assert W[:, 2].sum() == pytest.approx(MASS * GRAVITY, rel=1e-6)
    assert np.allclose(W[:, 2], F_STATIC, rtol=1e-6)
    assert np.allclose(W[:, [0, 1, 3, 4, 5]], 0.0, atol=1e-6)
    assert np.allclose(cops(W), 0.0, atol=1e-8)  # CoP targets at the sole centres
    assert np.allclose(out["log_zmp"], [0.02, 0.0, 0.0, 0.02, 0.0, 0.0], atol=1e-8)
    assert np.allclose(out["log_dcm_error"], 0.0)
    assert s.events(ctx) == []
    if initialize:
        poses = s.initial_poses(ctx)
        assert np.allclose(poses[0][0], FEET["RF"]) and np.allclose(poses[1][1], np.eye(3))
    else:
        assert s.initial_poses(ctx) is None


def test_world_conversion_of_contact_states():
    """A rotating base with the contacts at rest in world changes nothing."""
    s = make()
    ctx_ref = feet_context(s)
    ref = outputs(s, ctx_ref)
    R_b = rot_z(0.3) @ rot_x(0.1)
    w_b = (0.1, -0.2, 0.3)
    s2 = make()
    ctx = s2.CreateDefaultContext()
    fix(s2, ctx, com_state(R=R_b, w=w_b),
        contact_states(positions_of(s2.contact_names), R_base=R_b, w_base=w_b), static_wrenches())
    s2.ExecuteInitializationEvents(ctx)
    out = outputs(s2, ctx)
    for name in OUTPUTS:
        assert np.allclose(out[name], ref[name], atol=1e-6), name
    assert np.allclose(out["desired_contact_accelerations"], 0.0, atol=1e-9)
    # A foot moving in world is damped: a_lin = -D_c v, a_ang = -D_c omega (world).
    world = contact_states(positions_of(s2.contact_names), R_base=R_b, w_base=w_b)
    R = R_b
    world[12:15] += R.T @ np.array([0.01, 0.0, 0.0])  # RF slides at 1 cm/s along world x
    world[15:18] += R.T @ np.array([0.0, 0.0, 0.02])  # and yaws at 0.02 rad/s
    fix(s2, ctx, contacts=world)
    acc = s2.GetOutputPort("desired_contact_accelerations").Eval(ctx).reshape(2, 6)
    assert np.allclose(acc[0], [-3.0, 0.0, 0.0, 0.0, 0.0, -6.0], atol=1e-6)


def test_com_offset_follows_dcm_law():
    cfg = FeetDampingConfig()  # explicit k_p = 5, k_i = 10, k_d = 0.5, T_i = 10, T_d = 1
    s = make(config=cfg)
    c = COM + [0.01, 0.0, 0.0]
    ctx = feet_context(s, com=com_state(c))
    out = outputs(s, ctx)
    # By hand (dcm.DcmFeedback.step from a zero filter state, one period):
    # omega = sqrt(g / 0.78); e_xi = xi_ref - xi_m = -0.01; the measured (static) wrenches
    # have their ZMP at z_ref, so e_z = 0.
    omega = math.sqrt(GRAVITY / 0.78)
    e = -0.01
    a_i = 1.0 - math.exp(-PERIOD / cfg.T_i)
    a_d = 1.0 - math.exp(-PERIOD / cfg.T_d)
    integral = a_i * e
    x = omega * e
    deriv = x - a_d * x
    cdd_x = omega * (cfg.k_p * e + cfg.k_i * integral + cfg.k_d * deriv)
    assert cdd_x == pytest.approx(-0.240, abs=2e-3)
    cdd = out["desired_com_acceleration"]
    assert cdd[0] == pytest.approx(cdd_x, rel=1e-9)
    assert cdd[1] == pytest.approx(0.0, abs=1e-12) and cdd[2] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(out["log_dcm_error"], [e, 0.0, 0.0])
    assert np.allclose(s.tick(ctx).dcm_state, [integral, 0.0, a_d * x, 0.0])
    # Desired ZMP: zero moment about the measured CoM, c_x - h cddot_x / g (forward).
    zmp_d = out["log_zmp"][3:]
    assert zmp_d[0] == pytest.approx(c[0] - 0.78 * cdd_x / GRAVITY, rel=1e-9)
    assert zmp_d[0] > c[0] > COM[0]
    # The distributed wrenches carry it (to the 0.5 % ankle-torque regularisation).
    W = out["desired_wrenches"].reshape(2, 6)
    assert W[:, 0].sum() == pytest.approx(MASS * cdd_x, rel=1e-2)
    assert W[:, 2].sum() == pytest.approx(MASS * GRAVITY, rel=1e-4)
    cop = cops(W)
    assert np.all(cop[:, 0] > 0.02)  # both foot CoPs forward of the sole centres
    zmp_achieved = 0.02 + cop[:, 0] @ W[:, 2] / W[:, 2].sum()  # flat feet, z = 0
    assert zmp_achieved == pytest.approx(zmp_d[0], abs=1e-3)


def _expected_damping(s, out, measured, rotations):
    """Per contact, (omega_raw in the contact frame, world angular acceleration), as
    docs/modelling_notes.md §14 states them."""
    cfg = s.config
    A_x, A_y = cfg.A_cop
    g = cfg.vel_filter_gain
    Wd = out["desired_wrenches"].reshape(-1, 6)
    Wm = np.asarray(measured).reshape(-1, 6)
    res = []
    for i, R in enumerate(rotations):
        f_z = Wm[i, 2]
        cop_d = cops(Wd)[i]
        cop_m = cops(Wm)[i]
        tau_d = cop_torque_target(cop_d, f_z)
        w = np.array([A_y * (Wm[i, 3] - tau_d[0]), A_x * (Wm[i, 4] - tau_d[1]), 0.0])
        # docs/modelling_notes.md §14:
        # omega_x = A_y f_z (cop_y,m - cop_y,d), omega_y = -A_x f_z (cop_x,m - cop_x,d).
        assert w[0] == pytest.approx(A_y * f_z * (cop_m[1] - cop_d[1]))
        assert w[1] == pytest.approx(-A_x * f_z * (cop_m[0] - cop_d[0]))
        w = np.clip(w, -cfg.max_angular_velocity, cfg.max_angular_velocity)
        res.append((w, cfg.contact_task_damping * (R @ ((1.0 - g) * w))))
    return res


@pytest.mark.parametrize("yaw_rf", [0.0, math.pi / 2])
def test_foot_damping_sign_and_output(yaw_rf):
    s = make()
    rotations = [rot_z(yaw_rf), np.eye(3)]
    measured = static_wrenches().reshape(2, 6)
    ctx = feet_context(s, rotations=rotations)
    measured[0, 4] = 4.0  # RF: tau_y,m > tau_y,d (the CoP is behind its target)
    measured[0, 3] = -3.0  # RF: tau_x,m < tau_x,d
    fix(s, ctx, wrenches=measured)
    out = outputs(s, ctx)
    acc = out["desired_contact_accelerations"].reshape(2, 6)
    expected = _expected_damping(s, out, measured, rotations)
    w_rf = expected[0][0]
    assert w_rf[1] > 0.0 and w_rf[0] < 0.0 and w_rf[2] == 0.0
    assert w_rf[1] == pytest.approx(0.01 * (4.0 - cop_torque_target(
        cops(out["desired_wrenches"])[0], measured[0, 2])[1]))
    assert np.allclose(s.tick(ctx).omega_raw, [w for w, _ in expected], atol=1e-12)
    for i in range(2):
        assert np.allclose(acc[i, 3:], expected[i][1], atol=1e-9)
    # About the RF's own axes: D_c (1 - g) A (tau_m - tau_d), positive about y, negative about x
    # (the measured torques also move the measured ZMP, hence the DCM derivative term and the
    # desired CoPs a little: tau_d is not exactly zero).
    local = rotations[0].T @ acc[0, 3:]
    assert local[1] > 2.0 and local[0] < -1.0 and local[2] == pytest.approx(0.0, abs=1e-12)
    # Linear part: only the foot force difference (vertical, world) after D_c.
    Wd = out["desired_wrenches"].reshape(2, 6)
    vL, vR = foot_force_difference(Wd[1, 2], Wd[0, 2], measured[1, 2], measured[0, 2],
                                   0.0, 0.0, 0.0, 0.0)
    assert np.allclose(acc[0, :3], [0.0, 0.0, 300.0 * vR], atol=1e-9)
    assert np.allclose(acc[1, :3], [0.0, 0.0, 300.0 * vL], atol=1e-9)


def test_foot_damping_filter_state_and_clamp():
    s = make()
    measured = static_wrenches().reshape(2, 6)
    measured[0, 4] = 200.0  # 2 rad/s unclamped -> 0.3
    ctx = feet_context(s, wrenches=measured)
    fix(s, ctx, wrenches=measured)
    assert s.tick(ctx).omega_raw[0, 1] == pytest.approx(0.3)
    for k in range(1, 4):
        xd = s.AllocateDiscreteVariables()
        s.CalcForcedDiscreteVariableUpdate(ctx, xd)
        ctx.SetDiscreteState(xd)
        assert s.filtered_foot_omega(ctx)[0, 1] == pytest.approx(0.3 * (1.0 - 0.8 ** k))


def test_initial_pose_error_and_drift_compensation():
    s = make()
    ctx = feet_context(s)
    moved = [np.array(FEET["RF"]) + [0.0, 0.0, 0.001], FEET["LF"]]
    fix(s, ctx, contacts=contact_states(moved))
    acc = s.GetOutputPort("desired_contact_accelerations").Eval(ctx).reshape(2, 6)
    Wd = s.GetOutputPort("desired_wrenches").Eval(ctx).reshape(2, 6)
    m = static_wrenches().reshape(2, 6)
    vL, vR = foot_force_difference(Wd[1, 2], Wd[0, 2], m[1, 2], m[0, 2], 0.0, 0.0, 0.0, 0.001)
    assert vR < 0.0  # the raised foot is pulled back down
    assert acc[0, 2] == pytest.approx(1.0 * (-0.001) + 300.0 * vR)
    assert acc[1, 2] == pytest.approx(300.0 * vL)


def test_integral_accumulates_with_forced_updates():
    cfg = FeetDampingConfig()
    s = make(config=cfg)
    ctx = feet_context(s, com=com_state(COM + [0.01, 0.0, 0.0]))
    a = 1.0 - math.exp(-PERIOD / cfg.T_i)
    for k in range(1, 6):
        xd = s.AllocateDiscreteVariables()
        s.CalcForcedDiscreteVariableUpdate(ctx, xd)
        ctx.SetDiscreteState(xd)
        assert s.dcm_state(ctx)[0] == pytest.approx(-0.01 * (1.0 - (1.0 - a) ** k), rel=1e-9)
        assert s.dcm_state(ctx)[1] == 0.0


def test_integral_saturates_in_a_simulator():
    cfg = FeetDampingConfig(T_i=0.02)
    s = make(config=cfg)
    builder = DiagramBuilder()
    stab = builder.AddSystem(s)
    for port, value in (
        ("com_state", com_state(COM + [0.1, 0.0, 0.0])),
        ("contact_states", contact_states(positions_of(s.contact_names), c=COM + [0.1, 0.0, 0.0])),
        ("measured_wrenches", static_wrenches()),
    ):
        src = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(src.get_output_port(), stab.GetInputPort(port))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.Initialize()
    sim.AdvanceTo(0.3)
    ctx = stab.GetMyContextFromRoot(sim.get_context())
    assert s.initial_poses(ctx) is not None
    I = s.dcm_state(ctx)[:2]
    assert I[0] == pytest.approx(-cfg.integral_saturation) and I[1] == 0.0
    # The output uses the saturated integral: k_i I = -0.5 dominates the law.
    out = outputs(s, ctx)
    omega = s.omega
    e = -0.1
    x = omega * e
    M = s.dcm_state(ctx)[2]
    a_d = 1.0 - math.exp(-PERIOD / cfg.T_d)
    M_next = M + a_d * (x - M)
    expected = omega * (cfg.k_p * e + cfg.k_i * (-0.05) + cfg.k_d * (x - M_next))
    assert out["desired_com_acceleration"][0] == pytest.approx(expected, rel=1e-9)
    assert s.events(ctx) == []


def test_zero_wrench_input_uses_static_distribution():
    s = make()
    ctx = feet_context(s, com=com_state(COM + [0.01, 0.0, 0.0]), wrenches=np.zeros(12))
    out = outputs(s, ctx)
    assert all(np.all(np.isfinite(v)) for v in out.values())
    assert s.tick(ctx).used_static_wrenches
    ref = make()
    ctx_ref = feet_context(ref, com=com_state(COM + [0.01, 0.0, 0.0]))
    out_ref = outputs(ref, ctx_ref)
    for name in OUTPUTS:
        assert np.allclose(out[name], out_ref[name], atol=1e-5), name  # QP tolerance
    # Before initialization too.
    ctx2 = feet_context(s, wrenches=np.zeros(12), initialize=False)
    assert all(np.all(np.isfinite(v)) for v in outputs(s, ctx2).values())
    # A nearly unloaded robot ("in the air"): finite, no foot damping, no ZMP measurement.
    fix(s, ctx, wrenches=np.tile([0.0, 0.0, 0.4, 0.01, 0.0, 0.0], 2))
    out = outputs(s, ctx)
    assert all(np.all(np.isfinite(v)) for v in out.values())
    assert s.tick(ctx).in_the_air
    assert np.allclose(s.tick(ctx).omega_raw, 0.0)
    assert s.events(ctx) == [] and s.events(ctx2) == []


def test_nan_input_is_guarded():
    s = make()
    ctx = feet_context(s)
    bad = com_state()
    bad[0] = np.nan
    fix(s, ctx, com=bad)
    out = outputs(s, ctx)
    assert all(np.all(np.isfinite(v)) for v in out.values())
    assert np.allclose(out["desired_contact_accelerations"], 0.0)
    assert np.allclose(out["desired_wrenches"].reshape(2, 6)[:, 2], F_STATIC, rtol=1e-6)
    assert s.events(ctx) and s.events(ctx)[-1]["kind"] == "nan_guard"
    assert set(s.events(ctx)[-1]) == {"time", "system", "kind", "detail"}
    before = s.dcm_state(ctx)
    xd = s.AllocateDiscreteVariables()
    s.CalcForcedDiscreteVariableUpdate(ctx, xd)
    ctx.SetDiscreteState(xd)
    assert np.array_equal(s.dcm_state(ctx), before)
    assert s.initial_poses(ctx) is not None


@pytest.mark.parametrize("names", [("RF", "LF", "RH"), ("RF", "LF", "RH", "LH")])
def test_hands_on_a_table(names):
    s = make(names)
    n = len(names)
    positions = positions_of(names)
    ctx = s.CreateDefaultContext()
    fix(s, ctx, com_state(), contact_states(positions), np.zeros(6 * n))
    s.ExecuteInitializationEvents(ctx)
    static = s.static_distribution([(np.asarray(p), np.eye(3)) for p in positions])
    assert static.reshape(n, 6)[:, 2].sum() == pytest.approx(MASS * GRAVITY, rel=1e-6)
    c = COM + [0.01, -0.005, 0.0]
    fix(s, ctx, com=com_state(c, v=(0.02, 0.0, 0.0)), contacts=contact_states(positions, c=c),
        wrenches=static)
    out = outputs(s, ctx)
    assert all(np.all(np.isfinite(v)) for v in out.values())
    W = out["desired_wrenches"].reshape(n, 6)
    for i, name in enumerate(names):
        hx, hy, mu = SPECS[name]
        assert np.max(contact_wrench_cone(mu, hx, hy) @ W[i]) <= 1e-6
        assert W[i, 2] >= 15.0 - 1e-6
    cdd = out["desired_com_acceleration"]
    assert W[:, :3].sum(axis=0) == pytest.approx(MASS * (cdd + [0.0, 0.0, GRAVITY]), rel=2e-2, abs=0.5)
    # CoP damping on the hands is optional.
    measured = static.reshape(n, 6).copy()
    measured[2, 4] += 2.0  # RH: tau_y,m above its target
    fix(s, ctx, wrenches=measured)
    assert s.tick(ctx).omega_raw[2, 1] > 0.0
    s_nd = make(names, config=FeetDampingConfig(damp_hands=False))
    ctx_nd = s_nd.CreateDefaultContext()
    fix(s_nd, ctx_nd, com_state(c), contact_states(positions, c=c), measured)
    assert np.allclose(s_nd.tick(ctx_nd).omega_raw[2:], 0.0)
    # A few simulated ticks.
    builder = DiagramBuilder()
    stab = builder.AddSystem(make(names))
    for port, value in (("com_state", com_state(c)), ("contact_states", contact_states(positions, c=c)),
                        ("measured_wrenches", static)):
        src = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(src.get_output_port(), stab.GetInputPort(port))
    sim = Simulator(builder.Build())
    sim.AdvanceTo(0.02)
    sctx = stab.GetMyContextFromRoot(sim.get_context())
    assert all(np.all(np.isfinite(stab.GetOutputPort(p).Eval(sctx))) for p in OUTPUTS)
    assert stab.events(sctx) == []


def test_omega_z_from_contact_stiffness_and_pole_placement():
    s = make(stiffness=TABLE_I_A)
    est = zmp_lag_from_contact(6e4, 2e3, 800.0, MASS, 0.78, c_rot_total=30.0, n_contacts=2,
                               A_cop=0.01, A_dfz=1e-4, dt=PERIOD, vel_filter_gain=0.8)
    assert s.omega_z_source == "zmp_lag_from_contact"
    assert s.omega_z == pytest.approx(est.omega_z)
    assert s.omega_z == pytest.approx(1.0 / (1.1 / 3.0 - PERIOD / math.log(0.8)))  # 2.694 rad/s
    assert s.omega == pytest.approx(math.sqrt(GRAVITY / 0.78))
    # Hands do not enter the estimate.
    s4 = make(("RF", "LF", "RH", "LH"), stiffness={**TABLE_I_A, "RH": (2e4, 4e3, 180, 30),
                                                    "LH": (1e4, 4e3, 90, 30)})
    assert s4.omega_z == pytest.approx(s.omega_z)
    pp = FeetDampingConfig(gains_mode="pole_placement")
    s_pp = make(config=pp, stiffness=TABLE_I_A)
    raw = pole_placement_gains(-10.0, -5.0, -1.0, omega=s_pp.omega, omega_z=s.omega_z, T_i=10.0)
    assert s_pp.gains_unclamped == raw
    assert raw.exceeds_mc_rtc_limits()
    assert (s_pp.gains.k_p, s_pp.gains.k_i, s_pp.gains.k_d) == (20.0, 100.0, 2.0)
    assert make(config=FeetDampingConfig(gains_mode="pole_placement", clamp_gains=False),
                stiffness=TABLE_I_A).gains == raw
    assert make().omega_z == 10.0 and make().omega_z_source == "default"
    assert make(config=FeetDampingConfig(omega_z=7.0), stiffness=TABLE_I_A).omega_z == 7.0


def test_deterministic_and_cheap():
    s = make()
    c = COM + [0.004, -0.002, 0.001]
    measured = static_wrenches().reshape(2, 6)
    measured[0, 3:5] = [1.0, -2.0]
    results = []
    for _ in range(2):
        ctx = feet_context(s, com=com_state(c, v=(0.01, 0.0, 0.0)), wrenches=measured)
        results.append(outputs(s, ctx))
    for name in OUTPUTS:
        assert np.array_equal(results[0][name], results[1][name])
    # Per-tick cost: one cache evaluation serves every output (generous bound).
    com = com_state(c)
    times = []
    for k in range(100):
        com[0] = c[0] + 1e-5 * k
        fix(s, ctx, com=com)
        t0 = time.perf_counter()
        for name in OUTPUTS:
            s.GetOutputPort(name).Eval(ctx)
        times.append(time.perf_counter() - t0)
    assert np.median(times) < 3e-3
