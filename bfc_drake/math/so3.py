"""Rotations and cross products: S(·), its inverse, the axis-sine map Θ, exp on SO(3) and
the inverse of its right Jacobian.

Pure numpy. The reduced model's orientation errors (paper Appendix) are
Θ(R R*ᵀ) with the axis-sine map Θ(R) = vee((R − Rᵀ)/2) = sin(θ)·axis (§III.A);
its retraction is the exponential map (Rodrigues' formula). Every function here is
the one definition the package uses: `skew`, `vee`, `axis_sine` and `exp_so3` take
single vectors/matrices or stacks (..., 3) / (..., 3, 3); `cross` is a 3-vector
cross product cheaper per call than ``np.cross``.
"""

import math

import numpy as np

__all__ = ["skew", "vee", "axis_sine", "axis_sine_jacobian", "exp_so3", "right_jacobian_inverse", "cross"]


def skew(v) -> np.ndarray:
    """S(v), the cross-product matrix (``skew(a) @ b == np.cross(a, b)``).

    Works on one 3-vector or on stacks (..., 3) -> (..., 3, 3).
    """
    v = np.asarray(v, float)
    if v.ndim == 1:  # one vector: a literal is cheaper than the stacked fill below
        x, y, z = v
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def vee(M: np.ndarray) -> np.ndarray:
    """Inverse of ``skew`` for skew-symmetric matrices (..., 3, 3) -> (..., 3)."""
    return np.stack([M[..., 2, 1], M[..., 0, 2], M[..., 1, 0]], axis=-1)


def axis_sine(R: np.ndarray) -> np.ndarray:
    """Θ(R) = vee((R − Rᵀ)/2) = sin(θ)·axis, the Appendix's orientation error (§III.A).

    Works on one 3 × 3 matrix or on stacks (..., 3, 3) -> (..., 3).
    """
    if R.ndim == 2:  # one matrix (the per-tick PDs): np.array is cheaper than np.stack
        return 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2],
                           R[..., 0, 2] - R[..., 2, 0],
                           R[..., 1, 0] - R[..., 0, 1]], axis=-1)


def axis_sine_jacobian(E: np.ndarray) -> np.ndarray:
    """J(E) with Θ(E exp(S(a))) ≈ Θ(E) + J(E) a, i.e. J = ½(tr(E) I − Eᵀ).

    Also Θ(exp(S(a)) E) ≈ Θ(E) + ½(tr(E) I − E) a (transpose of E's role).
    """
    return 0.5 * (np.trace(E, axis1=-2, axis2=-1)[..., None, None] * np.eye(3)
                  - np.swapaxes(E, -1, -2))


def exp_so3(phi: np.ndarray) -> np.ndarray:
    """Rodrigues' formula exp(S(φ)) on stacks (..., 3) -> (..., 3, 3)."""
    phi = np.asarray(phi, float)
    th2 = np.sum(phi * phi, axis=-1)[..., None, None]
    th = np.sqrt(th2)
    small = th2 < 1e-8
    safe = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th2 / 6.0 + th2 * th2 / 120.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - th2 / 24.0 + th2 * th2 / 720.0, (1.0 - np.cos(safe)) / (safe * safe))
    K = skew(phi)
    return np.eye(3) + a * K + b * (K @ K)


def right_jacobian_inverse(phi: np.ndarray) -> np.ndarray:
    """J_r⁻¹(φ) for one 3-vector: φ̇ = J_r⁻¹ ω_b for R = R₀ exp(S(φ)), Ṙ = R S(ω_b)
    (its series below |φ| = 1e-5)."""
    th = float(np.linalg.norm(phi))
    S = skew(phi)
    if th < 1e-5:
        c = 1.0 / 12.0 + th * th / 720.0
    else:
        c = 1.0 / th ** 2 - (1.0 + math.cos(th)) / (2.0 * th * math.sin(th))
    return np.eye(3) + 0.5 * S + c * (S @ S)


def cross(a, b) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs ~50 µs a call in the closed loop: too slow per tick)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
