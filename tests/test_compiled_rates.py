"""The motion reference's compiled right-hand side against its numpy formulas.

``bfc.motion.compiled_rates`` spells out numpy's own order of operations (OpenBLAS's fused
multiply-adds, einsum's sums) so that a reference built on it is the numpy reference bit
for bit, not merely to round-off. Here each kernel is compared with the numpy expression
it stands for, and whole references (a weight shift; contacts removed, added and holding a
load) built both ways, at zero tolerance where ``matches_numpy()`` says this machine's
numpy orders its products as the kernels do (else skipped: the reference then uses numpy),
and to 1e-12 anywhere. The faster scalar paths of the path, the schedule and the dense
output are compared with the numpy formulas they replace, at zero tolerance (they are
pure Python floats, the same on any machine).
"""

from __future__ import annotations

import math
import pickle
import struct

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from bfc_drake.bfc.design import design_balance_force_controller, with_free_contacts
from bfc_drake.bfc.equilibrium import distribute_wrenches, split_limits
from bfc_drake.bfc.model import ReducedContact
from bfc_drake.bfc.motion import compiled_rates as cr
from bfc_drake.bfc.motion.contact_schedule import ContactEvent, ContactSchedule
from bfc_drake.bfc.motion.fixed_step import HermiteDense
from bfc_drake.bfc.motion.path import CoMKeyframePath, CoMMove, point_toward
from bfc_drake.bfc.motion.reference import MotionReference
from bfc_drake.math.so3 import axis_sine, exp_so3, right_jacobian_inverse, skew

MASS = 77.0
INERTIA = np.diag([8.0, 7.0, 2.0])
COM = np.array([0.02, 0.0, 0.78])
FOOT = (0.115, 0.065)
WEIGHTS = (1e4, 1e4, 1.0, 1e4, 1e4, 1e4)

def same(a, b) -> bool:
    """Equal bit for bit (the sign of a zero included)."""
    a, b = np.ascontiguousarray(a, float), np.ascontiguousarray(b, float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def close(a, b) -> bool:
    return np.allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, float(np.abs(b).max(initial=0.0))))


def operands(rng, shape, zeros: bool):
    """Random operands over 8 decades; with `zeros`, half of them ±0."""
    a = rng.normal(size=shape) * np.exp(rng.uniform(-4.0, 4.0, size=shape))
    if zeros:
        a[rng.random(shape) < 0.5] = 0.0
        a *= np.where(rng.random(shape) < 0.5, -1.0, 1.0)
    return a


# --------------------------------------------------------------------------- the kernels

@pytest.mark.parametrize("zeros", [False, True])
def test_products_are_numpys(zeros):
    rng = np.random.default_rng(3)
    out, v = np.empty((3, 3)), np.empty(3)
    check = same if cr.matches_numpy() else close
    for _ in range(500):
        A, B = operands(rng, (3, 3), zeros), operands(rng, (3, 3), zeros)
        x, w = operands(rng, 3, zeros), operands(rng, (1, 6), zeros)
        cr._mm(A, B, out)
        assert check(out, A @ B)
        cr._mtm(A, B, out)
        assert check(out, np.swapaxes(A[None], 1, 2)[0] @ B)
        cr._mv(A, x, v, 1.0)
        assert check(v, A @ x)
        cr._mv(A, x, v, -1.0)
        assert check(v, -A @ x)
        cr._mtv(A, x, v)
        assert check(v, A.T @ x)
        R = np.stack([A, B])
        wl = np.concatenate([w, operands(rng, (1, 6), zeros)])
        T = np.swapaxes(R, 1, 2) @ R[::-1]
        expected = np.concatenate([np.einsum("nij,nj->ni", T, wl[:, :3]),
                                   np.einsum("nij,nj->ni", T, wl[:, 3:])], axis=1)
        assert check(cr.deflected_wrenches(R, np.ascontiguousarray(R[::-1]), wl), expected)


def test_exp_and_the_right_jacobian_inverse_are_the_numpy_formulas():
    """Both branches of each (small angles by their series)."""
    rng = np.random.default_rng(4)
    check = same if cr.matches_numpy() else close
    out = np.empty((3, 3))
    for _ in range(2000):
        phi = rng.normal(size=3) * 10.0 ** rng.uniform(-8.0, 0.0)
        cr._exp_so3(*phi, out)
        assert check(out, exp_so3(phi)) and check(out, exp_so3(phi[None])[0])
        cr._right_jacobian_inverse(*phi, 2.0, out)
        assert check(out, right_jacobian_inverse(phi))


def test_split_kernels_are_the_scheduled_splits_numpy():
    """held_wrench and prescribed_wrenches against ``_scheduled_split``'s statements."""
    rng = np.random.default_rng(5)
    check = same if cr.matches_numpy() else close
    n = 4
    for _ in range(300):
        pos, com = rng.normal(size=(n, 3)), rng.normal(size=3)
        rot = np.stack([exp_so3(rng.normal(size=3)) for _ in range(n)])
        idx = rng.permutation(n)[:3]
        forces = rng.uniform(0.0, 300.0, size=3)
        held = np.zeros(6)
        for i, fz in zip(idx, forces, strict=True):
            f = rot[i] @ np.array([0.0, 0.0, fz, 0.0, 0.0, 0.0])[:3]
            held[:3] += f
            held[3:] += np.cross(pos[i] - com, f)
        assert check(cr.held_wrench(pos, rot, com, idx.astype(np.int64), forces), held)
        shares = rng.normal(size=(n, 6)) * 100.0
        shares[rng.integers(n), 2] = -0.0
        sw, fw, floors = rng.random(3), rng.random(3), rng.uniform(0.0, 20.0, 3)
        wl, applied = np.zeros((n, 6)), np.zeros(6)
        for k, i in enumerate(idx):
            wl[i] = sw[k] * shares[i]
            wl[i, 2] += fw[k] * min(floors[k], max(float(shares[i][2]), 0.0))
            f = rot[i] @ wl[i, :3]
            applied[:3] += f
            applied[3:] += np.cross(pos[i] - com, f) + rot[i] @ wl[i, 3:]
        got_wl = np.zeros((n, 6))
        got = cr.prescribed_wrenches(pos, rot, com, idx.astype(np.int64), shares, sw, fw, floors, got_wl)
        assert check(got, applied) and check(got_wl, wl)


def test_split_limits_are_distribute_wrenches_rows():
    """The cached limit rows are the rows distribute_wrenches built per call (written out)."""
    contacts = [ReducedContact("A", [0.0, 0.1, 0.0], np.eye(3), 3e4, 1e3, 400.0, 15.0, half_size=FOOT,
                               mu=0.7),
                ReducedContact("B", [0.3, -0.2, 0.7], np.eye(3), 2e4, 1e3, 400.0, 15.0,
                               half_size=(0.05, 0.06))]
    A, lo, hi = split_limits(contacts)
    big, rows, los, his = 1e30, [], [], []
    for i, ct in enumerate(contacts):
        X, Y = ct.half_size
        o = 6 * i
        for coef, lb, ub in (
            ({o + 2: 1.0}, ct.f_min, big),
            ({o + 0: 1.0, o + 2: -ct.mu}, -big, 0.0), ({o + 0: 1.0, o + 2: ct.mu}, 0.0, big),
            ({o + 1: 1.0, o + 2: -ct.mu}, -big, 0.0), ({o + 1: 1.0, o + 2: ct.mu}, 0.0, big),
            ({o + 3: 1.0, o + 2: -Y}, -big, 0.0), ({o + 3: 1.0, o + 2: Y}, 0.0, big),
            ({o + 4: 1.0, o + 2: -X}, -big, 0.0), ({o + 4: 1.0, o + 2: X}, 0.0, big),
            ({o + 5: 1.0, o + 2: -ct.torsion_mu}, -big, 0.0), ({o + 5: 1.0, o + 2: ct.torsion_mu}, 0.0, big),
        ):
            row = np.zeros(12)
            for k, v in coef.items():
                row[k] = v
            rows.append(row)
            los.append(lb)
            his.append(ub)
    assert same(A, np.array(rows)) and same(lo, los) and same(hi, his)
    assert not A.flags.writeable and split_limits(contacts)[0] is A
    assert distribute_wrenches(MASS, [0.1, 0.0, 0.8], contacts).shape == (2, 6)


# --------------------------------------------------------------------------- the scalar paths

def test_path_samples_are_the_numpy_formulas():
    moves = [CoMMove(COM + [0.03, 0.05, -0.02], 0.9, 0.4, "a"), CoMMove(COM, 0.7, 0.0, "b")]
    for profile in ("minimum_jerk", "minimum_snap"):
        path = CoMKeyframePath.from_moves(COM, moves, initial_hold=0.2, profile=profile)
        blank = pickle.dumps(path)
        for t in np.concatenate([np.linspace(-0.1, 2.4, 2001), path.times]):
            s = path.sample(t)
            k = int(min(np.searchsorted(path.times, t, side="right") - 1, path.n_segments - 1))
            assert path.segment_at(t) == (k if t >= path.times[0] else -1)
            if not path.times[0] < t < path.times[-1]:
                continue
            T = path.times[k + 1] - path.times[k]
            tau = (t - path.times[k]) / T
            delta = path.positions[k + 1] - path.positions[k]
            law = [float(npoly.polyval(tau, path._coefficients[o])) for o in range(4)]
            assert s.segment == k and struct.pack("d", s.fraction) == struct.pack("d", law[0])
            assert same(s.position, path.positions[k] + law[0] * delta)
            assert same(s.velocity, law[1] / T * delta)
            assert same(s.acceleration, law[2] / T ** 2 * delta)
            assert same(s.jerk, law[3] / T ** 3 * delta)
        assert pickle.dumps(path) == blank  # the derived constants are not pickled


def test_dense_output_is_the_numpy_hermite():
    rng = np.random.default_rng(6)
    ts = np.linspace(0.1, 1.7, 1601)
    dense = HermiteDense(ts, rng.normal(size=(1601, 12)), rng.normal(size=(1601, 12)))
    blank = pickle.dumps(dense)
    for t in np.concatenate([rng.uniform(0.0, 1.8, 3000), ts[::50]]):
        k = int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 2))
        h = ts[k + 1] - ts[k]
        u = (t - ts[k]) / h
        h00, h10 = 2 * u ** 3 - 3 * u ** 2 + 1, u ** 3 - 2 * u ** 2 + u
        h01, h11 = -2 * u ** 3 + 3 * u ** 2, u ** 3 - u ** 2
        expected = (h00 * dense.ys[k] + h10 * h * dense.dys[k] + h01 * dense.ys[k + 1]
                    + h11 * h * dense.dys[k + 1])
        assert same(dense(t), expected)
    assert pickle.dumps(dense) == blank


def test_held_phases_are_the_computed_ones():
    hand = ContactEvent("hand", 2, "add", 0.3, travel=0.4, switch=0.1, ramp=0.3, height=0.05, load=0.2)
    lift = ContactEvent("lift", 0, "remove", 1.3, ramp=0.3, switch=0.1, travel=0.2, height=0.02)
    schedule = ContactSchedule(3, [hand, lift])
    blank = pickle.dumps(schedule)
    for t in np.linspace(-0.5, 3.0, 3501):
        for i in range(3):
            a, b = schedule.phase(t, i), ContactSchedule(3, [hand, lift]).phase(t, i)
            assert a == b
    assert schedule.phase(2.5, 0) is schedule.phase(2.6, 0)  # risen: one object
    assert pickle.dumps(schedule) == blank


# --------------------------------------------------------------------------- whole references

def feet():
    return [ReducedContact(nm, [0.02, y, 0.0], np.eye(3), 3e4, 1e3, 400.0, 15.0, half_size=FOOT)
            for nm, y in (("RF", -0.1), ("LF", 0.1))]


def references(build):
    """The reference `build(compiled=...)` returns, compiled (forced) and in numpy."""
    fast, slow = build(True), build(False)
    assert fast._compiled() is not None and slow._compiled() is None
    return fast, slow


def assert_same_references(fast, slow, times):
    check = same if cr.matches_numpy() else close
    assert len(fast._pieces) == len(slow._pieces)
    for (a0, b0, p), (a1, b1, q) in zip(fast._pieces, slow._pieces, strict=True):
        assert (a0, b0) == (a1, b1)
        for f in ("ts", "ys", "dys") if hasattr(p, "ts") else ():
            assert check(getattr(p, f), getattr(q, f))
    assert check(fast.initial_deflection, slow.initial_deflection)
    assert check(fast.final_deflection, slow.final_deflection)
    for t in times:
        a, b = fast.sample(t), slow.sample(t)
        assert check(a.x_star.as_array(), b.x_star.as_array()) and check(a.u_star, b.u_star)
        assert check(a.x_star_rate, b.x_star_rate)
        assert check(a.wrenches_local, b.wrenches_local) and a.split_within_limits == b.split_within_limits
        com = fast.path.position(t)
        assert check(fast.static_share_at(com, t), slow.static_share_at(com, t))
        pos, rot = fast.contact_poses(fast.deflection(t), t)
        assert check(pos, slow.contact_poses(slow.deflection(t), t)[0])
        assert check(fast.split_wrenches(com, np.zeros(3), pos, rot, t)[0],
                     slow.split_wrenches(com, np.zeros(3), pos, rot, t)[0])
    s, wl = fast.quasi_static_deflection(fast.path.positions[-1])
    s1, wl1 = slow.quasi_static_deflection(slow.path.positions[-1])
    assert check(s, s1) and check(wl, wl1)


def test_a_weight_shift_is_the_numpy_reference():
    """RK4 at 1 ms in the deflected frames (scenario (d)'s reference) and the adaptive DOP853."""
    gains = design_balance_force_controller(MASS, INERTIA, COM, np.eye(3), feet(), wrench_weights=WEIGHTS)
    goal = point_toward(COM, np.array([0.02, 0.1, 0.0]), 0.5)
    path = CoMKeyframePath.from_moves(COM, [CoMMove(goal, 0.4, 0.1, "shift"), CoMMove(COM, 0.4, 0.0, "back")],
                                      profile="minimum_snap")
    for step in (0.001, None):
        fast, slow = references(lambda compiled, step=step: MotionReference.from_gains(
            gains, path, wrench_weights=WEIGHTS, integration_step=step, settle_time=0.1, compiled=compiled))
        assert_same_references(fast, slow, np.linspace(-0.05, fast.end_time + 0.05, 23))


def test_a_load_weighted_weight_shift_is_the_numpy_reference():
    """The same shift with the load-weighted split (``bfc.load_weighted_split``: its second
    pass on the compiled QP's rows): bit for bit the numpy reference, and not the least-norm
    one (the right foot, unloaded toward 25 % of the weight, is asked less lateral force)."""
    from bfc_drake.bfc.load_weighted_split import LoadWeighting

    gains = design_balance_force_controller(MASS, INERTIA, COM, np.eye(3), feet(), wrench_weights=WEIGHTS)
    goal = point_toward(COM, np.array([0.02, 0.1, 0.0]), 0.5)
    path = CoMKeyframePath.from_moves(COM, [CoMMove(goal, 0.4, 0.1, "shift"), CoMMove(COM, 0.4, 0.0, "back")],
                                      profile="minimum_snap")

    weighted = LoadWeighting(threshold=0.9)

    def build(compiled, weighting=weighted):
        return MotionReference.from_gains(gains, path, wrench_weights=WEIGHTS, integration_step=0.001,
                                          settle_time=0.1, compiled=compiled, load_weighting=weighting)

    fast, slow = references(build)
    assert_same_references(fast, slow, np.linspace(-0.05, fast.end_time + 0.05, 23))
    plain = build(True, None)
    t = 0.35  # the shift's end, decelerating: a lateral force on the light right foot
    assert abs(fast.sample(t).wrenches_local[0, 1]) < 0.5 * abs(plain.sample(t).wrenches_local[0, 1])
    # A friction margin takes the numpy path (its rows are not the compiled template's).
    assert build(None, LoadWeighting(threshold=0.9, friction_margin=0.3))._compiled() is None


def test_contacts_removed_added_and_holding_a_load_are_the_numpy_reference(monkeypatch):
    """A third contact put down with 20 % of the weight held, then a foot lifted while it holds
    it (the held load, the ramps, the split over the others and around the prescribed ones),
    in the rest frames (scenarios (e) and (f)'s references)."""
    contacts = feet() + [ReducedContact("H", [0.3, 0.0, 0.05], np.eye(3), 2e4, 1e3, 300.0, 15.0,
                                        half_size=(0.05, 0.06))]
    com = COM + [0.08, 0.06, 0.0]
    sub = design_balance_force_controller(MASS, INERTIA, com, np.eye(3), contacts[:2], wrench_weights=WEIGHTS)
    gains = with_free_contacts(sub, contacts, {2: 0.05})
    hand = ContactEvent("hand", 2, "add", 0.2, travel=0.3, switch=0.1, ramp=0.3, height=0.05, load=0.2)
    lift = ContactEvent("lift", 0, "remove", 1.0, ramp=0.3, switch=0.1, travel=0.2, height=0.02)
    path = CoMKeyframePath.from_moves(com, [CoMMove(com, 0.5, 1.2, "stay")])
    held = []
    kernel = cr.held_wrench
    monkeypatch.setattr(cr, "held_wrench", lambda *args: held.append(1) or kernel(*args))
    fast, slow = references(lambda compiled: MotionReference.from_gains(
        gains, path, schedule=ContactSchedule(3, [hand, lift]), wrench_weights=WEIGHTS,
        integration_step=0.001, split_frames="rest", settle_time=0.1, compiled=compiled))
    assert held  # the split over the others around a held load ran
    assert_same_references(fast, slow, np.concatenate([np.linspace(0.0, fast.end_time, 19),
                                                       [0.55, 0.6, 0.65, 1.05, 1.2, 1.35, 1.45]]))


def test_the_compiled_path_is_this_process_own():
    """A pickled reference keeps its arrays and `compiled` choice, not the kernels' state."""
    gains = design_balance_force_controller(MASS, INERTIA, COM, np.eye(3), feet(), wrench_weights=WEIGHTS)
    path = CoMKeyframePath.from_moves(COM, [CoMMove(COM + [0.0, 0.02, 0.0], 0.2, 0.0, "a")])
    ref = MotionReference.from_gains(gains, path, integration_step=0.001, settle_time=0.05)
    ref.sample(0.1)
    assert "_compiled_path" in vars(ref)
    loaded = pickle.loads(pickle.dumps(ref))
    assert "_compiled_path" not in vars(loaded) and loaded.compiled is None
    assert same(loaded.sample(0.1).u_star, ref.sample(0.1).u_star)
    assert math.isfinite(loaded.settle_residual)
    # The min_friction split (an LP) has no compiled path.
    lp = MotionReference.from_gains(gains, path, split="min_friction", integration_step=0.001,
                                    settle_time=0.05)
    assert lp._compiled() is None


def test_skew_axis_sine_agree_with_the_kernels_layout():
    """The kernels' skew and axis-sine layouts are so3's."""
    S = np.empty((3, 3))
    cr._skew(1.0, -2.0, 3.0, S)
    assert same(S, skew([1.0, -2.0, 3.0]))
    E = exp_so3([0.1, 0.2, -0.3])
    assert same(0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]]), axis_sine(E))
