"""The one-call-a-tick kernels and per-context memos against what they stand for, bit for bit.

Each fused kernel of `compiled_kernels` (one call where a tick made several) must give the
same bits as the calls it replaces, on random inputs and on the edge cases that take
another path (a non-finite input, a bound that binds); the closed loop's metrics and
log.npz are compared at zero tolerance as in docs/results/performance.md, "Behaviour check".
The same holds for the systems' cheaper per-tick paths: the logger's and the F/T noise's
per-context memos, the push generator between pushes and the kinematics' stacked outputs.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bfc_drake.math import compiled_kernels as ck


@pytest.fixture
def rng():
    return np.random.default_rng(23)


def _same(a, b):
    """Bit for bit: dtype, shape and bytes (so -0.0 and NaN payloads count)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("n", [2, 4])
def test_contact_and_com_states_are_the_relative_kinematics_and_the_com_state(n, rng):
    nv = 32
    R_WC = Rotation.random(n, random_state=rng).as_matrix()
    X = np.concatenate([R_WC, rng.normal(size=(n, 3, 1))], axis=2)
    R = Rotation.random(random_state=rng).as_matrix()
    args = (X, rng.normal(size=nv), rng.normal(size=(n, 6, nv)), rng.normal(size=(n, 6)),
            rng.normal(size=(3, nv)), rng.normal(size=3), R, rng.normal(size=3), rng.normal(size=3),
            rng.normal(size=3), np.asfortranarray(rng.normal(size=(3, nv))), rng.normal(size=3))
    p_rel, R_rel, v_rel, w_rel, J_rel, bias, flat = ck.relative_contact_kinematics(*args)
    J_rel2, bias2, flat2, com_state = ck.contact_and_com_states(*args)
    assert _same(J_rel, J_rel2) and _same(bias, bias2) and _same(flat, flat2)
    _, _, _, _, _, _, _, w, p_com, v_com, _, _ = args
    assert _same(com_state, np.concatenate([p_com, v_com, R.ravel(), w]))
    rows = flat2.reshape(n, 18)  # the per-contact terms are the stacked states' slices
    assert _same(rows[:, 0:3], p_rel) and _same(rows[:, 3:12].reshape(n, 3, 3), R_rel)
    assert _same(rows[:, 12:15], v_rel) and _same(rows[:, 15:18], w_rel)


@pytest.mark.parametrize("case", ["moving", "still", "saturated", "nan"])
def test_passivity_actuation_is_the_saturated_torques(case, rng):
    nv, nu = 14, 8
    L = rng.normal(size=(nv, nv))
    M = np.asfortranarray(L @ L.T + nv * np.eye(nv))
    Mdot = np.asfortranarray(rng.normal(size=(nv, nv)))
    Cv, tau_g, F, a_dot, alpha_r = (rng.normal(size=nv) for _ in range(5))
    v = np.zeros(nv) if case == "still" else rng.normal(size=nv)
    if case == "nan":
        a_dot[3] = np.nan
    B = np.asfortranarray(np.vstack([np.zeros((nv - nu, nu)), np.eye(nu)]))
    u_max = np.full(nu, 0.5 if case == "saturated" else 1e3)
    alpha_r.flags.writeable = False  # a discrete state's value, as the loop reads it
    ref = ck.saturate(ck.passivity_torques(M, Cv, tau_g, F, Mdot, v, a_dot, alpha_r - v, 0.7, B), u_max)
    got = ck.passivity_actuation(M, Cv, tau_g, F, Mdot, v, a_dot, alpha_r, 0.7, B, u_max)
    assert _same(got[0], ref[0]) and got[1] == ref[1] == (case != "nan")


@pytest.mark.parametrize("leak", [0.0, 2.0])
def test_reference_velocity_update_integrates_or_resets(leak, rng):
    a_r, a_dot, v = rng.normal(size=10), rng.normal(size=10), rng.normal(size=10)
    a_r.flags.writeable = False
    assert _same(ck.reference_velocity_update(a_r, a_dot, 1e-3, leak, v, 2, 5),
                 ck.integrate_reference_velocity(a_r, a_dot, 1e-3, leak, v, 2, 5))
    a_dot[7] = np.inf
    reset = ck.reference_velocity_update(a_r, a_dot, 1e-3, leak, v, 2, 5)
    assert _same(reset, v) and reset is not v
    assert _same(ck.difference(a_r, v), a_r - v)


def _qp_inputs(rng, nv=14, n=2):
    iv = np.arange(6, nv)
    L = rng.normal(size=(nv, nv))
    return dict(J_rel=rng.normal(size=(n, 6, nv)), bias=rng.normal(size=(n, 6)), u_des=rng.normal(size=6 * n),
                q=rng.normal(size=nv + 1), v=rng.normal(size=nv), iq=iv + 1, iv=iv,
                q_ref=rng.normal(size=nv - 6), kp=25.0, kd=10.0, W_contact=100.0, W_posture=1.0, reg=1e-4,
                bound=np.full(nv - 6, 1e3), M=np.asfortranarray(L @ L.T + nv * np.eye(nv)),
                tau_g=rng.normal(size=nv), F=rng.normal(size=nv), Cv=rng.normal(size=nv), base=np.arange(6))


@pytest.mark.parametrize("case", ["inside", "binds", "nan"])
def test_whole_body_qp_step_is_the_steps_or_defers(case, rng):
    k = _qp_inputs(rng)
    if case == "nan":
        k["u_des"][1] = np.nan
    H, f = ck.whole_body_qp_terms(*(k[a] for a in ("J_rel", "bias", "u_des", "q", "v", "iq", "iv", "q_ref",
                                                   "kp", "kd", "W_contact", "W_posture", "reg")))
    if case == "binds":  # half the free minimizer's largest entry: a bound binds
        k["bound"] = np.full(len(k["iv"]), 0.5 * np.abs(np.linalg.solve(H, -f)).max())
    vdot, done = ck.whole_body_qp_step(**k)
    if case != "inside":
        assert not done and vdot.size == 0
        return
    qdd, inside = ck.interior_box_qp(H, f, k["bound"])
    assert done and inside
    assert _same(vdot, ck.base_acceleration(k["M"], k["tau_g"], k["F"], k["Cv"], qdd, k["base"], k["iv"]))


def test_add_row_and_the_base_rotation(rng):
    a, block = rng.normal(size=12), rng.normal(size=(5, 12))
    assert _same(ck.add_row(a, block, 3), a + block[3])
    x = rng.normal(size=20)
    R, w = ck.base_rotation_and_rate(x, 2, 11)
    # The arithmetic it took over, on numpy's scalars.
    q0, q1, q2, q3 = x[2:6]
    s = 2.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    sa, sb, sc = s * q1, s * q2, s * q3
    wa, wb, wc = q0 * sa, q0 * sb, q0 * sc
    aa, ab, ac, bb, bc, cc = q1 * sa, q1 * sb, q1 * sc, q2 * sb, q2 * sc, q3 * sc
    ref = np.array([[1.0 - bb - cc, ab - wc, ac + wb], [ab + wc, 1.0 - aa - cc, bc - wa],
                    [ac - wb, bc + wa, 1.0 - aa - bb]])
    assert _same(R, ref) and _same(w, x[11:14])
    with np.errstate(divide="ignore", invalid="ignore"):  # numpy's error model: no exception
        R0, _ = ck.base_rotation_and_rate(np.zeros(8), 0, 4)
    assert not np.isfinite(R0).all()


def test_base_rows_over_mass_and_the_finite_checks(rng):
    M, Cv = np.asfortranarray(rng.normal(size=(12, 12))), rng.normal(size=12)
    J, a = ck.base_rows_over_mass(M, Cv, 3, 77.5)
    ref_J = M[3:6] / 77.5
    assert _same(J, ref_J) and J.flags.f_contiguous == ref_J.flags.f_contiguous and _same(a, Cv[3:6] / 77.5)
    x, u, w = rng.normal(size=7), rng.normal(size=4), rng.normal(size=6)
    assert ck.finite_inputs(x, u, w) == (True, True)
    w[2] = np.nan
    assert ck.finite_inputs(x, u, w) == (True, False)
    u[0] = -np.inf
    assert ck.finite_inputs(x, u, w) == (False, False)


def test_the_central_difference_kernels(rng):
    q, qd = rng.normal(size=9), rng.normal(size=9)
    plus, minus = ck.perturbed_positions(q, qd, 1e-6)
    assert _same(plus, q + 1e-6 * qd) and _same(minus, q - 1e-6 * qd)
    A, B = np.asfortranarray(rng.normal(size=(7, 7))), np.asfortranarray(rng.normal(size=(7, 7)))
    D = ck.central_difference(A, B, 1e-6)
    ref = (A - B) / (2 * 1e-6)
    assert _same(D, ref) and D.flags.f_contiguous and ref.flags.f_contiguous


# -- the systems' per-tick paths ------------------------------------------------------

def test_context_memo_is_per_context_and_copied_with_it():
    from pydrake.systems.framework import LeafSystem

    from bfc_drake.systems.context_memo import ContextMemo

    class _Holder(LeafSystem):
        def __init__(self):
            super().__init__()
            self.memo = ContextMemo(self, "memo", {"values": []})

    system = _Holder()
    a, b = system.CreateDefaultContext(), system.CreateDefaultContext()
    system.memo.get(a)["values"].append(1)
    assert system.memo.get(a) is system.memo.get(a) and system.memo.get(a)["values"] == [1]
    assert system.memo.get(b)["values"] == []  # another context: its own, from the model
    clone = a.Clone()
    system.memo.get(clone)["values"].append(2)
    assert system.memo.get(clone)["values"] == [1, 2] and system.memo.get(a)["values"] == [1]
    a.DisableCaching()  # the no-op calc at each read leaves the object as it is
    assert system.memo.get(a)["values"] == [1]
    assert system.memo.model == {"values": []}


def test_logger_samples_per_context_in_port_order():
    from bfc_drake.systems.logger import RunLogger

    logger = RunLogger({"a": 2, "b": 3}, 1e-3)
    ctx = logger.CreateDefaultContext()
    logger.GetInputPort("a").FixValue(ctx, [1.0, 2.0])
    logger.GetInputPort("b").FixValue(ctx, [3.0, 4.0, 5.0])
    logger._sample(ctx)
    ctx.SetTime(1e-3)
    logger.GetInputPort("b").FixValue(ctx, [6.0, 7.0, 8.0])
    logger._sample(ctx)
    clone = ctx.Clone()
    assert np.array_equal(logger.data(ctx, "b"), [[3.0, 4.0, 5.0], [6.0, 7.0, 8.0]])
    assert np.array_equal(logger.data(ctx, "a"), [[1.0, 2.0], [1.0, 2.0]])
    assert np.array_equal(logger.times(ctx), [0.0, 1e-3])
    logger.clear(ctx)
    assert logger.data(ctx, "a").shape == (0, 2) and len(logger.times(ctx)) == 0
    assert logger.data(clone, "b").shape == (2, 3)  # the clone kept its own samples
    logger._sample(clone)  # and appends to its own lists, in port order
    assert np.array_equal(logger.data(clone, "a")[-1], [1.0, 2.0]) and len(logger.times(clone)) == 3
    assert logger.data(logger.CreateDefaultContext(), "a").shape == (0, 2)


def test_push_outputs_between_and_during_pushes():
    from bfc_drake.config.schema import PushConfig
    from bfc_drake.robot.humanoid import make_controller_plant
    from bfc_drake.systems.push import PushGenerator

    plant = make_controller_plant()
    pushes = [PushConfig(body="pelvis", force=(250.0, 0.0, 0.0), start=0.5, duration=0.1),
              PushConfig(body="pelvis", force=(0.0, -40.0, 10.0), start=0.55, duration=0.1)]
    push = PushGenerator(plant, pushes)
    ctx = push.CreateDefaultContext()
    for t in (0.0, 0.499, 0.5, 0.52, 0.55, 0.6, 0.62, 0.65, 1.0):
        ctx.SetTime(t)
        expected = sum(push.active_force(t).values(), np.zeros(3))
        assert _same(push.GetOutputPort("total_force").Eval(ctx), expected)
        forces = push.GetOutputPort("spatial_forces").Eval(ctx)
        assert len(forces) == len(push.active_force(t))
        for F in forces:
            assert _same(F.F_Bq_W.translational(), push.active_force(t)[F.body_index])


def test_the_kinematics_stacked_views_are_the_contact_states():
    from bfc_drake.plant.kinematics import RobotKinematics
    from bfc_drake.robot.humanoid import BASE_BODY, HUMANOID, make_controller_plant

    plant = make_controller_plant()
    kin = RobotKinematics(plant, HUMANOID.specs(["RF", "LF"]), BASE_BODY)
    rng = np.random.default_rng(5)
    x = plant.GetPositionsAndVelocities(plant.CreateDefaultContext())
    x[plant.num_positions():] = 0.3 * rng.standard_normal(plant.num_velocities())
    kin.set_state(x)
    flat, com_state = kin.contact_states(), kin.com_state()
    contacts = kin.contacts()
    for k, c in enumerate(contacts):
        s = flat[18 * k:18 * k + 18]
        assert _same(c.p_rel, s[0:3]) and _same(c.R_rel.ravel(), s[3:12])
        assert _same(c.v_rel, s[12:15]) and _same(c.w_rel, s[15:18])
    p, v = kin.com()
    R, w = kin.base_pose_velocity()
    assert _same(com_state, np.concatenate([p, v, R.ravel(), w]))
    # The same numbers from a context set by hand (no memo).
    fresh = RobotKinematics(plant, HUMANOID.specs(["RF", "LF"]), BASE_BODY)
    plant.SetPositionsAndVelocities(fresh.context, x)
    assert _same(fresh.contact_states(), flat) and _same(fresh.com_state(), com_state)


@pytest.mark.parametrize("noisy", [True, False])
def test_measured_wrenches_are_the_true_ones_plus_the_ticks_noise(noisy):
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.math import SpatialForce

    from bfc_drake.robot.humanoid import HUMANOID, make_controller_plant
    from bfc_drake.systems.sensors import NOISE_BLOCK, ForceTorqueSensors

    plant = make_controller_plant()
    sensors = ForceTorqueSensors(plant, HUMANOID.specs(["RF", "LF"]), 1e-3, force_std=2.0 if noisy else 0.0,
                                 torque_std=0.5 if noisy else 0.0, seed=7)
    ctx = sensors.CreateDefaultContext()
    rng = np.random.default_rng(3)
    reactions = [SpatialForce(rng.normal(size=3), rng.normal(size=3)) for _ in range(plant.num_joints())]
    poses = [RigidTransform(RollPitchYaw(rng.normal(size=3)), rng.normal(size=3))
             for _ in range(plant.num_bodies())]
    sensors.GetInputPort("reaction_forces").FixValue(ctx, reactions)
    sensors.GetInputPort("body_poses").FixValue(ctx, poses)
    true = sensors.GetOutputPort("true_wrenches").Eval(ctx)
    assert np.count_nonzero(true) == true.size
    for tick in (0, 1, NOISE_BLOCK - 1, NOISE_BLOCK, 3, 5 * NOISE_BLOCK + 2):
        ctx.SetTime(tick * 1e-3)
        measured = sensors.GetOutputPort("measured_wrenches").Eval(ctx)
        assert _same(measured, true + sensors.noise(tick * 1e-3))
        assert _same(sensors.noise(tick * 1e-3, ctx), sensors.noise(tick * 1e-3))
