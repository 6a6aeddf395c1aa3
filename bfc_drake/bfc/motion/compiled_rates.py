"""The reference's right-hand side compiled, with numpy's own floating-point operations.

``MotionReference`` (``bfc.motion.reference``) integrates the contacts' deflections with
RK4 at 1 ms: tens of thousands of right-hand sides per motion, each a few dozen numpy
calls on 3-vectors and 3 × 3 matrices (the contacts' poses, the split's equality rows,
the viscoelastic law's rates), where each call costs microseconds of dispatch for a few
flops. The kernels here do the same arithmetic in one call each, for the reference's
values to stay the same bit for bit (its x*(t), u*(t), the gains designed along it and the
closed loop's metrics), not merely to round-off.

That needs numpy's order of operations, which is not a hand loop's. numpy multiplies
3 × 3 matrices in OpenBLAS, whose kernels fuse multiply-adds (FMA, one rounding) in an
order of their own, and ``einsum`` sums in the order of its unrolled loop. Measured on
this package's numpy (OpenBLAS 0.3.31, an AVX-512 x86-64), per entry:

    A @ B (3 × 3, stacked, or A a transposed view): fma(a_i2, b_2j, fma(a_i1, b_1j, a_i0 b_0j))
    A @ x (A C-ordered):                             fma(a_i2, x_2, fma(a_i0, x_0, a_i1 x_1))
    Aᵀ @ x (A C-ordered):                            (a_0i x_0 + a_1i x_1) + a_2i x_2
    einsum("nij,nj->ni"):                            (a_i0 x_0 + a_i2 x_2) + a_i1 x_1
    ‖x‖ (a dot product), Σ x² over the last axis:   (x_0² + x_1²) + x_2²

and the products and einsum add their sums into a zeroed output (0 + s: a sum of −0
terms comes out +0).

``_fma`` is LLVM's fused multiply-add; numba without fastmath contracts nothing else,
and sin, cos, sqrt and pow are the C library's, as Python's and numpy's here. Another
machine's OpenBLAS may pick another kernel, with another order: ``matches_numpy()``
compares each kernel with the numpy formula it stands for on random operands, and the
reference uses the kernels only where they agree bit for bit (else its numpy formulas,
the same results more slowly). The numpy formulas are ``MotionReference``'s own
(``_poses``, ``_split_at_poses``, ``_rates``) and ``equilibrium.distribute_wrenches``'s.

Numba compiles each kernel on first use (a motion scenario's build) and caches it on
disk (``cache=True``), as ``math.compiled_kernels``.
"""

import functools
import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["contact_poses", "split_constraints", "held_wrench", "prescribed_wrenches", "deflected_wrenches",
           "deflection_rates", "matches_numpy"]


@intrinsic
def _fma(typingctx, a, b, c):
    """a·b + c rounded once (LLVM's llvm.fma), the FMA of OpenBLAS's kernels."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], fnty=ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True)
def _mm(A, B, out):
    """out = A @ B for 3 × 3 A, B, in numpy's (OpenBLAS's) order."""
    for i in range(3):
        for j in range(3):
            out[i, j] = 0.0 + _fma(A[i, 2], B[2, j], _fma(A[i, 1], B[1, j], A[i, 0] * B[0, j]))


@njit(cache=True)
def _mtm(A, B, out):
    """out = Aᵀ @ B (numpy's ``np.swapaxes(A, -1, -2) @ B``)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = 0.0 + _fma(A[2, i], B[2, j], _fma(A[1, i], B[1, j], A[0, i] * B[0, j]))


@njit(cache=True)
def _mv(A, x, out, sign):
    """out = (sign A) @ x for a C-ordered 3 × 3 A (sign ±1: numpy's ``-A @ x`` negates A)."""
    for i in range(3):
        a0, a1, a2 = sign * A[i, 0], sign * A[i, 1], sign * A[i, 2]
        out[i] = 0.0 + _fma(a2, x[2], _fma(a0, x[0], a1 * x[1]))


@njit(cache=True)
def _mtv(A, x, out):
    """out = Aᵀ @ x for a C-ordered 3 × 3 A."""
    for i in range(3):
        out[i] = 0.0 + ((A[0, i] * x[0] + A[1, i] * x[1]) + A[2, i] * x[2])


@njit(cache=True)
def _skew(x, y, z, S):
    """S = so3.skew((x, y, z))."""
    S[0, 0], S[0, 1], S[0, 2] = 0.0, -z, y
    S[1, 0], S[1, 1], S[1, 2] = z, 0.0, -x
    S[2, 0], S[2, 1], S[2, 2] = -y, x, 0.0


@njit(cache=True)
def _identity_plus_skew_terms(x, y, z, a, b, out):
    """out = (I + a·S) + b·S², S = [(x, y, z)]×, entry by entry in that order (the rotation's
    exponential and the right Jacobian's inverse, as numpy forms them)."""
    S = np.empty((3, 3))
    SS = np.empty((3, 3))
    _skew(x, y, z, S)
    _mm(S, S, SS)
    for i in range(3):
        for j in range(3):
            out[i, j] = ((1.0 if i == j else 0.0) + a * S[i, j]) + b * SS[i, j]


@njit(cache=True)
def _exp_so3(x, y, z, out):
    """out = so3.exp_so3((x, y, z)): Rodrigues' formula, I + a S + b S² in its order."""
    th2 = (x * x + y * y) + z * z
    if th2 < 1e-8:
        a = (1.0 - th2 / 6.0) + th2 * th2 / 120.0
        b = (0.5 - th2 / 24.0) + th2 * th2 / 720.0
    else:
        th = np.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / (th * th)
    _identity_plus_skew_terms(x, y, z, a, b, out)


@njit(cache=True)
def _right_jacobian_inverse(x, y, z, two, out):
    """out = so3.right_jacobian_inverse((x, y, z)); `two` = 2.0, passed at run time so
    that θ² is the C library's pow(θ, 2), as Python's ``th ** 2`` (not θ·θ, which it may
    differ from in the last bit)."""
    th = np.sqrt((x * x + y * y) + z * z)
    if th < 1e-5:
        c = 1.0 / 12.0 + th * th / 720.0
    else:
        c = 1.0 / th ** two - (1.0 + math.cos(th)) / (2.0 * th * math.sin(th))
    _identity_plus_skew_terms(x, y, z, 0.5, c, out)


@njit(cache=True)
def contact_poses(s, rest_positions, rest_rotations, offsets, normals, displaced):
    """The world contact positions (n, 3) and rotations (n, 3, 3) of the deflection state s
    (``MotionReference._poses``): p_cr + d (+ the schedule's offset along the normal where
    `displaced`), R_cr exp(S(φ))."""
    n = rest_positions.shape[0]
    pos = np.empty((n, 3))
    rot = np.empty((n, 3, 3))
    E = np.empty((3, 3))
    for i in range(n):
        for j in range(3):
            p = rest_positions[i, j] + s[6 * i + j]
            if displaced:
                p = p + offsets[i] * normals[i, j]
            pos[i, j] = p
        _exp_so3(s[6 * i + 3], s[6 * i + 4], s[6 * i + 5], E)
        _mm(rest_rotations[i], E, rot[i])
    return pos, rot


@njit(cache=True)
def split_constraints(A_template, upper, lower, positions, rotations, com, idx, mass, gravity, applied,
                      has_applied):
    """The constraint rows and bounds of ``distribute_wrenches`` for the contacts `idx`:
    A_template, upper and lower with their first 6 rows (Σ f + m g = 0, Σ (p_c − p) × f + t = 0)
    filled in, copies (A_template: those 6 rows and the contacts' inequality rows)."""
    A = A_template.copy()
    bu = upper.copy()
    bl = lower.copy()
    S = np.empty((3, 3))
    L = np.empty((3, 3))
    for k in range(idx.shape[0]):
        i = idx[k]
        R = rotations[i]
        _skew(positions[i, 0] - com[0], positions[i, 1] - com[1], positions[i, 2] - com[2], S)
        _mm(S, R, L)
        for r in range(3):
            for c in range(3):
                A[r, 6 * k + c] = R[r, c]
                A[3 + r, 6 * k + c] = L[r, c]
                A[3 + r, 6 * k + 3 + c] = R[r, c]
    for r in range(3):
        b = -mass * gravity[r]
        t = 0.0
        if has_applied:
            b = b - applied[r]
            t = t - applied[3 + r]
        bu[r] = b
        bl[r] = b
        bu[3 + r] = t
        bl[3 + r] = t
    return A, bu, bl


@njit(cache=True)
def held_wrench(positions, rotations, com, idx, normal_forces):
    """Σ over the contacts `idx` of the world wrench (force, torque about `com`) of the normal
    force `normal_forces[k]` along each contact frame's z (``_scheduled_split``'s held loads)."""
    held = np.zeros(6)
    share = np.zeros(3)
    f = np.empty(3)
    for k in range(idx.shape[0]):
        i = idx[k]
        share[2] = normal_forces[k]
        _mv(rotations[i], share, f, 1.0)
        rx, ry, rz = positions[i, 0] - com[0], positions[i, 1] - com[1], positions[i, 2] - com[2]
        for r in range(3):
            held[r] = held[r] + f[r]
        held[3] = held[3] + (ry * f[2] - rz * f[1])
        held[4] = held[4] + (rz * f[0] - rx * f[2])
        held[5] = held[5] + (rx * f[1] - ry * f[0])
    return held


@njit(cache=True)
def prescribed_wrenches(positions, rotations, com, idx, shares, share_weights, floor_weights, floors, wl):
    """The prescribed contacts' wrenches (``_scheduled_split``): for each contact i of `idx`, in
    order, wl[i] = share_weight · share + floor_weight · min(floor, max(share_z, 0)) on f_z;
    returns their world wrench (force, torque about `com`), summed in that order."""
    applied = np.zeros(6)
    f = np.empty(3)
    tq = np.empty(3)
    for k in range(idx.shape[0]):
        i = idx[k]
        for j in range(6):
            wl[i, j] = share_weights[k] * shares[i, j]
        z = shares[i, 2]
        m = 0.0 if 0.0 > z else z          # Python's max(z, 0.0)
        m = m if m < floors[k] else floors[k]   # Python's min(floor, m)
        wl[i, 2] = wl[i, 2] + floor_weights[k] * m
        _mv(rotations[i], wl[i, 0:3], f, 1.0)
        _mv(rotations[i], wl[i, 3:6], tq, 1.0)
        rx, ry, rz = positions[i, 0] - com[0], positions[i, 1] - com[1], positions[i, 2] - com[2]
        for r in range(3):
            applied[r] = applied[r] + f[r]
        applied[3] = applied[3] + ((ry * f[2] - rz * f[1]) + tq[0])
        applied[4] = applied[4] + ((rz * f[0] - rx * f[2]) + tq[1])
        applied[5] = applied[5] + ((rx * f[1] - ry * f[0]) + tq[2])
    return applied


@njit(cache=True)
def deflected_wrenches(rotations, rest_rotations, wl_rest):
    """Contact wrenches (n, 6) in the rest frames expressed in the deflected ones,
    (R_cᵀ R_cr) f and (R_cᵀ R_cr) t (``MotionReference._split_at_poses``, its einsum)."""
    n = rotations.shape[0]
    wl = np.empty((n, 6))
    T = np.empty((3, 3))
    for i in range(n):
        _mtm(rotations[i], rest_rotations[i], T)
        for r in range(3):
            for o in (0, 3):
                wl[i, o + r] = 0.0 + ((T[r, 0] * wl_rest[i, o] + T[r, 2] * wl_rest[i, o + 2])
                                      + T[r, 1] * wl_rest[i, o + 1])
    return wl


@njit(cache=True)
def deflection_rates(s, rotations, wl_split, rest_rotations, rest_frames, K_fp, K_fd_inv, K_tp, K_td_inv,
                     offset_rates, normals, scheduled, two):
    """``MotionReference._rates`` after the split: (ṡ (6n), ḋ (n, 3) world, ω_c (n, 3) world,
    the wrenches in the deflected frames (n, 6)). `wl_split`: the split's wrenches, in the
    rest frames where `rest_frames` (then turned into the deflected ones, as
    ``_split_at_poses``); `offset_rates`: the schedule's normal rates, added to ḋ where
    `scheduled`; `two` = 2.0 (``_right_jacobian_inverse``)."""
    n = rotations.shape[0]
    wl = deflected_wrenches(rotations, rest_rotations, wl_split) if rest_frames else wl_split
    ds = np.empty(6 * n)
    d_rate = np.empty((n, 3))
    w_world = np.empty((n, 3))
    a = np.empty(3)
    b = np.empty(3)
    w_body = np.empty(3)
    E = np.empty((3, 3))
    J = np.empty((3, 3))
    for i in range(n):
        R = rotations[i]
        # ḋ = −R_c K_fd⁻¹ (f_l + K_fp R_cᵀ d)
        _mtv(R, s[6 * i:6 * i + 3], a)
        _mv(K_fp[i], a, b, 1.0)
        for r in range(3):
            a[r] = wl[i, r] + b[r]
        _mv(K_fd_inv[i], a, b, 1.0)
        _mv(R, b, d_rate[i], -1.0)
        # ω_b = −K_td⁻¹ (t_l + K_tp Θ(exp(S(φ))))
        x, y, z = s[6 * i + 3], s[6 * i + 4], s[6 * i + 5]
        _exp_so3(x, y, z, E)
        a[0] = 0.5 * (E[2, 1] - E[1, 2])
        a[1] = 0.5 * (E[0, 2] - E[2, 0])
        a[2] = 0.5 * (E[1, 0] - E[0, 1])
        _mv(K_tp[i], a, b, 1.0)
        for r in range(3):
            a[r] = wl[i, 3 + r] + b[r]
        _mv(K_td_inv[i], a, w_body, -1.0)
        for r in range(3):
            ds[6 * i + r] = d_rate[i, r]
        _right_jacobian_inverse(x, y, z, two, J)
        _mv(J, w_body, ds[6 * i + 3:6 * i + 6], 1.0)
        _mv(R, w_body, w_world[i], 1.0)
    if scheduled:
        for i in range(n):
            for r in range(3):
                d_rate[i, r] = d_rate[i, r] + offset_rates[i] * normals[i, r]
    return ds, d_rate, w_world, wl


# ------------------------------------------------------------------ the check against numpy

def _same(a, b) -> bool:
    a, b = np.ascontiguousarray(a, float), np.ascontiguousarray(b, float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@functools.cache
def matches_numpy(trials: int = 100) -> bool:
    """Whether each kernel's arithmetic is numpy's on this machine, bit for bit: the products,
    einsum, norms, exp on SO(3) and the right Jacobian's inverse against the numpy formulas
    (``so3.exp_so3``, ``so3.right_jacobian_inverse``) on random operands, the angles
    spanning both of their branches. Once per process (about 50 ms)."""
    from bfc_drake.math.so3 import exp_so3, right_jacobian_inverse

    rng = np.random.default_rng(20240611)
    n = 4
    out = np.empty((3, 3))
    v = np.empty(3)
    for k in range(trials):
        A, B = rng.normal(size=(2, n, 3, 3)) * np.exp(rng.uniform(-4.0, 4.0, size=(2, n, 1, 1)))
        x = rng.normal(size=(n, 3)) * np.exp(rng.uniform(-4.0, 4.0, size=(n, 1)))
        w = rng.normal(size=(n, 6))
        if k % 2:  # zeros of both signs: a sum of them is +0 in numpy's products
            for a in (A, B, x, w):
                a[rng.random(a.shape) < 0.5] = 0.0
                a *= np.where(rng.random(a.shape) < 0.5, -1.0, 1.0)
        stacked, stacked_t = A @ B, np.swapaxes(A, 1, 2) @ B
        einsum = np.einsum("nij,nj->ni", A, w[:, 3:])
        for i in range(n):
            _mm(A[i], B[i], out)
            if not (_same(out, A[i] @ B[i]) and _same(out, stacked[i])):
                return False
            _mtm(A[i], B[i], out)
            if not _same(out, stacked_t[i]):
                return False
            _mv(A[i], x[i], v, 1.0)
            if not _same(v, A[i] @ x[i]):
                return False
            _mv(A[i], x[i], v, -1.0)
            if not _same(v, -A[i] @ x[i]):
                return False
            _mtv(A[i], x[i], v)
            if not _same(v, A[i].T @ x[i]):
                return False
            e = 0.0 + ((A[i, :, 0] * w[i, 3] + A[i, :, 2] * w[i, 5]) + A[i, :, 1] * w[i, 4])
            if not _same(e, einsum[i]):
                return False
            xi, yi = x[i], B[i, 0]
            cross = [xi[1] * yi[2] - xi[2] * yi[1], xi[2] * yi[0] - xi[0] * yi[2],
                     xi[0] * yi[1] - xi[1] * yi[0]]
            if not _same(cross, np.cross(xi, yi)):
                return False
            if not (float(np.linalg.norm(xi)) == math.sqrt((xi[0] * xi[0] + xi[1] * xi[1]) + xi[2] * xi[2])
                    and np.sum(x * x, axis=-1)[i] == (xi[0] * xi[0] + xi[1] * xi[1]) + xi[2] * xi[2]):
                return False
        # Rotation vectors from 1e-7 to 1 rad: both branches of exp and of J_r⁻¹.
        phi = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-7.0, 0.0, size=(n, 1))
        stack = exp_so3(phi)
        for i in range(n):
            _exp_so3(phi[i, 0], phi[i, 1], phi[i, 2], out)
            if not (_same(out, stack[i]) and _same(out, exp_so3(phi[i]))):
                return False
            _right_jacobian_inverse(phi[i, 0], phi[i, 1], phi[i, 2], 2.0, out)
            if not _same(out, right_jacobian_inverse(phi[i])):
                return False
    return True
