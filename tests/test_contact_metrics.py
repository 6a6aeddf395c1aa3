"""Slip and internal-force metrics (bfc_drake.plant.slip, bfc_drake.bfc.internal_forces), hand-built cases."""

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix

from bfc_drake.bfc.internal_forces import INTERNAL_WRENCH_LENGTH, grasp_matrix, internal_wrenches
from bfc_drake.plant.slip import tangential_slip
from bfc_drake.robot.contact_model import static_normal_forces

FEET = np.array([[0.02, -0.1, 0.0], [0.02, 0.1, 0.0]])
FLAT = np.array([np.eye(3), np.eye(3)])
MG = 77.0 * 9.81


def _static_feet_wrenches():
    """Least-norm wrenches holding 77 kg above the feet: no internal part by construction."""
    com = np.array([0.02, 0.0, 0.78])
    fz = static_normal_forces(77.0, com, FEET, [np.array([0, 0, 1.0])] * 2)
    W = np.zeros((2, 6))
    W[:, 2] = fz
    return W


def test_static_distribution_has_no_internal_force():
    W = _static_feet_wrenches()
    F_int, norm = internal_wrenches(W, FEET, FLAT)
    assert np.sum(W[:, 2]) == pytest.approx(MG)
    assert norm < 1e-9
    np.testing.assert_allclose(F_int, 0.0, atol=1e-9)


def test_feet_squeezing_each_other_with_no_net_force():
    """RF pushes +y, LF −y, along the line between them: a pure internal force."""
    W = _static_feet_wrenches()
    W[0, 1], W[1, 1] = 100.0, -100.0
    G = grasp_matrix(FEET, FLAT)
    np.testing.assert_allclose(G @ W.reshape(-1), G @ _static_feet_wrenches().reshape(-1), atol=1e-9)
    F_int, norm = internal_wrenches(W, FEET, FLAT)
    assert norm == pytest.approx(100.0 * np.sqrt(2))
    np.testing.assert_allclose(F_int[:, 1], [100.0, -100.0], atol=1e-9)
    np.testing.assert_allclose(F_int[:, [0, 2, 3, 4, 5]], 0.0, atol=1e-9)


def test_opposite_x_forces_balanced_by_yaw_torques():
    """RF −100 N and LF +100 N along x (the squeeze of scenario (a)) make a yaw couple of
    2·0.1·100 = 20 N·m; with yaw torques of −10 N·m at each foot cancelling it, the net
    wrench is zero and all of it is internal: ‖(f, τ/ℓ)‖ = √(2·100² + 2·100²)."""
    W = np.zeros((2, 6))
    W[0, 0], W[1, 0] = -100.0, 100.0
    couple = grasp_matrix(FEET, FLAT) @ W.reshape(-1)
    assert couple[5] == pytest.approx(-20.0)
    W[:, 5] = 10.0
    np.testing.assert_allclose(grasp_matrix(FEET, FLAT) @ W.reshape(-1), 0.0, atol=1e-12)
    F_int, norm = internal_wrenches(W, FEET, FLAT)
    np.testing.assert_allclose(F_int, W, atol=1e-9)
    assert norm == pytest.approx(np.sqrt(2 * 100**2 + 2 * (10 / INTERNAL_WRENCH_LENGTH) ** 2))


def test_internal_part_is_frame_and_reference_independent():
    """Rotating the contact frames (wrenches rotated with them) and moving the reference
    point leave the internal wrench unchanged; a net wrench alone has none."""
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(4, 3))
    rot = np.array([RotationMatrix(RollPitchYaw(rng.normal(size=3))).matrix() for _ in range(4)])
    W = rng.normal(size=(4, 6)) * [100, 100, 300, 10, 10, 5]
    F_int, norm = internal_wrenches(W, pos, rot)
    G = grasp_matrix(pos, rot)
    np.testing.assert_allclose(G @ F_int.reshape(-1), 0.0, atol=1e-8)  # invisible to the net wrench
    # The remainder is in the row space of G S⁻¹ in the scaled metric: re-projecting it gives 0.
    rest = W - F_int
    assert internal_wrenches(rest, pos, rot)[1] < 1e-8
    G_far = grasp_matrix(pos, rot, reference=[5.0, -3.0, 2.0])
    s = np.tile(np.r_[np.ones(3), np.full(3, 1 / INTERNAL_WRENCH_LENGTH)], 4)
    f = W.reshape(-1) * s
    Gs = G_far / s
    assert np.linalg.norm(f - np.linalg.pinv(Gs) @ Gs @ f) == pytest.approx(norm)
    # Time series input: the same per sample.
    F_series, n_series = internal_wrenches(np.stack([W, rest]), np.stack([pos, pos]), np.stack([rot, rot]))
    assert n_series[0] == pytest.approx(norm) and n_series[1] < 1e-8


def test_one_foot_sliding_a_known_distance():
    """RF slides 30 mm along x and 40 mm along y at 50 mm/s while LF stands still and
    the right foot also sinks 5 mm (deflection, not slip): slip 50 mm, speed 50 mm/s."""
    t = np.linspace(0, 1, 101)
    s = np.clip(t, 0, 1)
    p = np.tile(FEET, (len(t), 1, 1))
    p[:, 0, 0] += 0.03 * s
    p[:, 0, 1] += 0.04 * s
    p[:, 0, 2] -= 0.005 * s
    v = np.zeros_like(p)
    v[:, 0] = [0.03, 0.04, -0.005]
    slip, speed = tangential_slip(p, v, FLAT)
    np.testing.assert_allclose(slip[-1, 0], [0.03, 0.04], atol=1e-12)
    np.testing.assert_allclose(slip[:, 1], 0.0)
    np.testing.assert_allclose(speed[:, 0], 0.05)
    np.testing.assert_allclose(speed[:, 1], 0.0)


def test_slip_on_an_inclined_support():
    """On a 45° panel, motion along the panel's normal is deflection, along it slip."""
    R = RotationMatrix(RollPitchYaw(0.0, -np.pi / 4, 0.0)).matrix()  # normal tilted towards −x
    n, tx = R[:, 2], R[:, 0]
    p = np.zeros((3, 1, 3))
    p[1, 0] = 0.01 * n
    p[2, 0] = 0.01 * n + 0.02 * tx
    slip, _ = tangential_slip(p, np.zeros_like(p), R[None])
    np.testing.assert_allclose(slip[1, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(slip[2, 0], [0.02, 0.0], atol=1e-12)


def test_a_failed_split_solver_marks_its_samples_and_keeps_the_others(monkeypatch):
    """A solver failure of the min_friction metric (`SplitSolverError`) costs only its sample:
    NaN there, flagged in `failed`, and the other samples computed (a run's files are never
    lost to one metric's LP)."""
    from types import SimpleNamespace

    from bfc_drake.bfc.friction_split import SplitSolverError
    from bfc_drake.loop import metrics

    calls = []

    def flaky(contacts, net, com):
        calls.append(1)
        if len(calls) == 2:
            raise SplitSolverError("the friction split's LP at λ = 0.5 failed (daqp then highs: failed)")
        return 0.1

    monkeypatch.setattr(metrics, "min_friction_utilization", flaky)
    record = SimpleNamespace(friction=1.0, half_size=(0.1, 0.05))
    handles = SimpleNamespace(contacts={"RF": record, "LF": record}, contact_names=["RF", "LF"])
    T = 3
    t = np.array([0.0, 0.01, 0.02])
    W = np.zeros((T, 2, 6))
    W[:, :, 2] = 300.0
    W[:, :, 0] = 30.0
    positions = np.tile(np.array([[0.0, -0.1, 0.0], [0.0, 0.1, 0.0]]), (T, 1, 1))
    rotations = np.tile(np.eye(3), (T, 2, 1, 1))
    com = np.tile([0.0, 0.0, 0.8], (T, 1))
    times, u_min, excess, failed = metrics.friction_split_trace(handles, t, W, positions, rotations, com,
                                                                period=0.01)
    assert list(failed) == [False, True, False]
    assert np.isnan(u_min[1]) and np.isnan(excess[1])
    np.testing.assert_allclose(u_min[[0, 2]], 0.1)
    assert np.all(np.isfinite(excess[[0, 2]])) and excess[0] == excess[2]
