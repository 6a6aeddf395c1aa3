"""Internal contact wrenches: the part of the stacked contact wrenches the net wrench cannot see.

Pure numpy. With n contacts, each wrench F_i = (f_i, τ_i) in its contact frame C_i
(posed at R_i, p_i in the world), the grasp map G (6 × 6n) gives the total wrench
about a reference point c, in the world:

    G_i = [ R_i          0   ]
          [ [p_i − c]× R_i  R_i ],     W = Σ G_i F_i = G F.

The net wrench is what moves the CoM and the base (eq. 1); the internal wrench is
the projection of F on null(G): F_int = (I − G⁺G) F. null(G) does not depend on c
(moving the reference point multiplies G on the left by an invertible matrix), so
any reference gives the same F_int; we use the mean contact position.

**Metric and scaling of the torque rows.** Forces (N) and torques (N·m) are mixed in
F, and G⁺ is a least-squares inverse, so the projection depends on how a torque is
weighed against a force. We project in the scaled coordinates F̃_i = (f_i, τ_i/ℓ),
ℓ = INTERNAL_WRENCH_LENGTH = 0.1 m (about the half-length of a sole, 0.115 m, and a
palm, 0.0525–0.0675 m): a moment τ counts as the pair of forces ±τ/ℓ that would make it
at the edge of the contact. The projection is orthogonal in that metric, F̃_int =
(I − G̃⁺G̃) F̃ with G̃ = G·diag(I₃, ℓ·I₃), and `internal_force` is ‖F̃_int‖ in N (the
norm of the stacked vector: two feet squeezing each other with ±100 N along the
line between them give 100·√2 N).
"""

import numpy as np

INTERNAL_WRENCH_LENGTH = 0.1  # m, ℓ: torques are weighed as τ/ℓ against forces


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def grasp_matrix(positions, rotations, reference=None) -> np.ndarray:
    """G (6 × 6n): contact-frame wrenches (f, τ) → total world wrench (f, τ) about `reference`.

    Args:
        positions: (n, 3) world positions of the contact frames.
        rotations: (n, 3, 3) their world rotations R_WC.
        reference: the moment reference point; None = the mean contact position.
    """
    p = np.asarray(positions, float)
    R = np.asarray(rotations, float)
    c = p.mean(axis=0) if reference is None else np.asarray(reference, float)
    n = len(p)
    G = np.zeros((6, 6 * n))
    for i in range(n):
        G[:3, 6 * i:6 * i + 3] = R[i]
        G[3:, 6 * i:6 * i + 3] = skew(p[i] - c) @ R[i]
        G[3:, 6 * i + 3:6 * i + 6] = R[i]
    return G


def _scaling(n: int, length: float) -> np.ndarray:
    """diag of S: F̃ = S F, torques divided by ℓ."""
    return np.tile(np.r_[np.ones(3), np.full(3, 1.0 / length)], n)


def internal_wrenches(wrenches, positions, rotations, length: float = INTERNAL_WRENCH_LENGTH):
    """The internal part of each sample's contact wrenches, and its norm.

    Args:
        wrenches: (T, n, 6) contact wrenches (f, τ) in their contact frames (or (n, 6)).
        positions: (T, n, 3) contact frame positions, world (or (n, 3)).
        rotations: (T, n, 3, 3) contact frame rotations R_WC (or (n, 3, 3)).
        length: ℓ of the torque scaling (m).

    Returns (F_int, norm): F_int (T, n, 6) the internal wrenches in the contact
    frames and in N and N·m (F_int = S⁻¹ (I − G̃⁺G̃) S F), and norm (T,) = ‖S F_int‖ (N).
    """
    F = np.asarray(wrenches, float)
    single = F.ndim == 2
    if single:
        F, positions, rotations = F[None], np.asarray(positions)[None], np.asarray(rotations)[None]
    T, n, _ = F.shape
    s = _scaling(n, length)
    out = np.zeros_like(F)
    norms = np.zeros(T)
    for k in range(T):
        G_scaled = grasp_matrix(positions[k], rotations[k]) / s  # G S⁻¹
        f = F[k].reshape(-1) * s
        f_int = f - np.linalg.pinv(G_scaled) @ (G_scaled @ f)
        norms[k] = np.linalg.norm(f_int)
        out[k] = (f_int / s).reshape(n, 6)
    if single:
        return out[0], norms[0]
    return out, norms
