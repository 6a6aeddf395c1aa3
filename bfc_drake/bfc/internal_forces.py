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

import dataclasses as dc

import daqp
import numpy as np

from bfc_drake.math.so3 import skew
from bfc_drake.math.wrenches import contact_wrench_cone

INTERNAL_WRENCH_LENGTH = 0.1  # m, ℓ: torques are weighed as τ/ℓ against forces
INTERNAL_FORCE_MODES = ("measured", "regulated")
INFEASIBLE_FALLBACKS = ("least_internal", "nearest_measured")
SOFT_LIMIT_CURVATURE = 1.0  # ε of the soft limits' ½ ε σ² (1/N): keeps the soft QP strictly convex
SPLIT_COP_MARGIN = 0.02  # m: the min_friction split's CoP margin unless split_cop_margin says otherwise


@dc.dataclass
class InternalForceConfig:
    """What the torque layer's −Jᵀ F term (eq. 2) uses for the internal wrenches.

    Args:
        mode: `measured`: the paper's eq. (2), F = F_measured whole (its internal part
            then does a random walk with the sensor noise under stiction, and closes
            an unstable loop with regularized friction: docs/results/internal_forces.md).
            `regulated`: F = (I − P) F_measured + P F_d, the net part as measured and
            the internal part P F_d from a friction- and CoP-aware distribution of the
            measured net wrench (`InternalForceRegulator`), plus a bounded integral
            of the internal error.
        friction_margin: the distribution keeps ‖(f_x, f_y)‖ ≤ (1 − margin)·μ·f_z (an
            8-facet pyramid inscribed in that cone, as the constrained BFC's).
        cop_margin: the CoP region is the sole or palm shrunk by this on every side (m).
            0 (the default): the face itself. A margin binds when a push tips a loaded
            foot onto its edge, and the distribution then moves with the measured net
            wrench at a gain the loop cannot hold: with 0.02 m the feet's tangential forces
            chatter at 20–40 Hz (±60–70 N) after (a)'s oblique-backward pushes and a foot
            slides at 200–210 N; with 0 the same pushes end in a fall at 310–320 N
            (docs/results/atlas.md, "The regulator's CoP margin").
        split_cop_margin: with `split: min_friction`, the margin of the split's own CoP
            regions (x*, the preload, the regulator's anchor); None: SPLIT_COP_MARGIN,
            0.02 m. An anchor on the regulator's own CoP limit keeps the limit active or
            not by the sensor noise, tick by tick (docs/results/internal_forces.md, "The
            friction-optimal split in the loop").
        min_normal_force: f_z ≥ this in the distribution (N).
        integral_gain: k_i (1/s) of z ← z + k_i·δt·P (F_d − F_measured), z added to
            the internal part; 0 = none (the internal force is set open loop).
        integral_limit: |z| ≤ this per component, forces in N and torques in N·m·(1/ℓ)
            (the scaled metric of this module).
        infeasible_fallback: F_d on a tick where no split of the measured net wrench fits
            the limits. `least_internal`: (I − P) F_measured, the least internal wrench
            (with an anchor, the anchor's internal part on it). `nearest_measured`: the
            wrenches nearest F_measured (the same metric) with its net wrench and
            f_z ≥ min_normal_force, the friction, CoP and yaw rows left out
            (`InternalDistribution.solve`'s `floors_only`): no step of the commanded
            wrench where the limits stop fitting. On a light contact at the edge of its
            sole the least internal wrench is such a step, the net wrench's least-norm
            share: 100–117 N on a foot that carries 8–37 N (docs/results/atlas.md, "The sideways
            slide: the regulator's fallback").
        soft_limits: ρ (N): with ρ > 0 the distribution's friction, CoP and yaw rows are
            soft, C_r x ≤ σ_r, σ_r ≥ 0, with ρ σ_r + ½ σ_r² added to its cost (an exact
            penalty: where the limits hold with multipliers below ρ the solution is the
            hard one); the net wrench and the floors stay hard. The distribution is then
            a continuous function of the measured net wrench through the ticks where the
            limits stop fitting, and `infeasible_fallback` applies only where the floors
            do not fit. A tick whose distribution lies beyond the limits (by over 1e-6 N)
            is reported as `distribution_infeasible`. 0: hard limits. With the CoP regions
            at the faces themselves (`cop_margin` 0), hard limits toggle between feasible
            and not from tick to tick when a push leaves both CoPs on the toe edges, and
            each toggle steps the commanded internal wrench (177 N fore-aft in one tick,
            then 473 N of internal force, in (a)'s 250 N push; soft: 4 N;
            docs/results/atlas.md, "The regulator's CoP margin").
    """

    mode: str = "measured"
    friction_margin: float = 0.3
    cop_margin: float = 0.0
    min_normal_force: float = 15.0
    integral_gain: float = 0.0
    integral_limit: float = 50.0
    split_cop_margin: float | None = None
    infeasible_fallback: str = "least_internal"
    soft_limits: float = 1000.0

    @property
    def split_region_margin(self) -> float:
        """The CoP margin of the min_friction split: `split_cop_margin`, else SPLIT_COP_MARGIN."""
        return SPLIT_COP_MARGIN if self.split_cop_margin is None else self.split_cop_margin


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


def internal_projector(positions, rotations, length: float = INTERNAL_WRENCH_LENGTH) -> np.ndarray:
    """P (6n × 6n) with P F the internal part of F (contact-frame wrenches, N and N·m).

    P = S⁻¹ (I − G̃⁺G̃) S: an orthogonal projector in the scaled metric (S: torques / ℓ),
    idempotent, with G P = 0 and P F = F for F in null(G).
    """
    n = len(positions)
    s = _scaling(n, length)
    G_scaled = grasp_matrix(positions, rotations) / s
    P_scaled = np.eye(6 * n) - np.linalg.pinv(G_scaled) @ G_scaled
    return P_scaled * s[None, :] / s[:, None]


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


def friction_facets(mu: float, facets: int = 8) -> np.ndarray:
    """Rows C (facets × 6) with C w ≤ 0 ⇒ ‖(f_x, f_y)‖ ≤ μ f_z: a pyramid inscribed in the cone."""
    th = 2 * np.pi * np.arange(facets) / facets
    C = np.zeros((facets, 6))
    C[:, 0], C[:, 1], C[:, 2] = np.cos(th), np.sin(th), -mu * np.cos(np.pi / facets)
    return C


def contact_limit_rows(mu: float, half_x: float, half_y: float) -> np.ndarray:
    """The distribution's rows C (20 × 6) of one contact, C w ≤ 0: the 8-facet friction
    pyramid (`friction_facets`) and the CoP and yaw rows of the rectangle's wrench cone
    (`contact_wrench_cone`'s rows 4–15), each of unit norm."""
    C = np.vstack([friction_facets(mu), contact_wrench_cone(mu, half_x, half_y)[4:]])
    return C / np.linalg.norm(C, axis=1, keepdims=True)


def _grasp_blocks(positions, rotations, reference) -> np.ndarray:
    """`grasp_matrix` of (n, 3) positions and (n, 3, 3) rotations about `reference` (3,),
    the contacts' blocks filled at once (the same products as `grasp_matrix`'s loop)."""
    n = len(positions)
    G = np.zeros((6, n, 6))
    Rt = rotations.transpose(1, 0, 2)
    G[:3, :, :3] = Rt
    G[3:, :, 3:] = Rt
    G[3:, :, :3] = (skew(positions - reference) @ rotations).transpose(1, 0, 2)
    return G.reshape(6, 6 * n)


class InternalDistribution:
    """`least_internal_distribution` for fixed limits, for a caller that solves it at every
    tick (`systems.internal_force_regulator`).

    The QP's rows that depend only on the limits (each contact's `contact_limit_rows` and
    its f_z row, in the scaled variables x = S F), its cost and its senses are built once;
    `solve` adds the net-wrench equality of the contacts' current poses and gives exactly
    (bit for bit) `least_internal_distribution`'s result.

    Without active limits the QP's solution is known in closed form: with the projector
    P = S⁻¹ P̃ S of the scaled grasp map G̃ = G S⁻¹ (6 × 6n, of full row rank: each
    surface contact's 6 × 6 block is invertible),

        P̃ = I − G̃ᵀ (G̃ G̃ᵀ)⁻¹ G̃,      F_u = (I − P) F_m + P F_a,

    the stationary point of ‖S (F − F_a)‖² on G F = G F_m (`unconstrained`). A convex QP's
    optimum is its equality-constrained stationary point whenever that point satisfies
    every inequality, so if F_u meets every limit (`satisfies_limits`, tested exactly:
    no tolerance) it is the QP's solution and DAQP need not run; otherwise `solve`. The
    same P is `internal_projector`'s (null(G) does not depend on the moment point, and
    this one takes the frame's origin, the QP's), from a 6 × 6 solve instead of a pseudo-
    inverse: the two agree to rounding (~1e-15 relative), not bit for bit.
    """

    def __init__(self, limits, length: float = INTERNAL_WRENCH_LENGTH):
        """`limits`: per contact (μ, half_x, half_y) of the region to stay in (margins
        applied); `length`: ℓ of the torque scaling (m)."""
        limits = [tuple(float(v) for v in lim) for lim in limits]
        n = len(limits)
        self.n = n
        self.length = length
        self.scaling = _scaling(n, length)
        s = self.scaling
        # The rows exactly as `least_internal_distribution` builds them (same products).
        rows, upper, lower, floor_rows, limit_rows = [], [], [], [], []
        r = 6
        for i, (mu, hx, hy) in enumerate(limits):
            C = contact_limit_rows(mu, hx, hy)
            block = np.zeros((C.shape[0] + 1, 6 * n))
            block[:C.shape[0], 6 * i:6 * i + 6] = C
            block[C.shape[0], 6 * i + 2] = 1.0
            rows.append(block / s)
            limit_rows.append(block[:C.shape[0]])
            upper.append(np.r_[np.zeros(C.shape[0]), 1e30])
            lower.append(np.r_[np.full(C.shape[0], -1e30), 0.0])
            r += C.shape[0] + 1
            floor_rows.append(r - 1)
        m = 6 + sum(len(b) for b in rows)
        self._A = np.zeros((m, 6 * n))
        self._A[6:] = np.vstack(rows)
        self._upper = np.concatenate([np.zeros(6)] + upper)
        self._lower = np.concatenate([np.zeros(6)] + lower)
        self._floor_rows = np.array(floor_rows)
        self._sense = np.zeros(m, dtype=np.int32)
        self._sense[:6] = 5  # the net wrench: equality
        self._H = np.eye(6 * n)
        self._eye = np.eye(6 * n)
        self._zero_f = np.zeros(6 * n)
        self._origin = np.zeros(3)
        self._limit_rows = np.vstack(limit_rows)  # every contact's C_i on F (6n,): C F ≤ 0
        self._cone_rows = np.ones(m, bool)  # the rows of the C_i (not the net wrench, not the floors)
        self._cone_rows[:6] = False
        self._cone_rows[self._floor_rows] = False
        self._soft = None  # `_soft_problem`, built on the first soft solve

    def grasp(self, positions, rotations) -> np.ndarray:
        """G (6 × 6n) about the origin of the poses' frame (`grasp_matrix`, reference 0)."""
        return _grasp_blocks(np.asarray(positions, float), np.asarray(rotations, float), self._origin)

    def projector(self, G, weights=None) -> np.ndarray:
        """P (6n × 6n) = S⁻¹ (I − G̃ᵀ (G̃ G̃ᵀ)⁻¹ G̃) S, G̃ = G S⁻¹, of the grasp map `G`
        (`grasp`): `internal_projector`'s, to rounding. With `weights` w (6n,, > 0) the metric
        of the scaled variables is diag(w): P̃ = I − W⁻¹G̃ᵀ(G̃ W⁻¹ G̃ᵀ)⁻¹G̃, so that
        (I − P) F_m is the w-weighted least-norm split of the net wrench (a load-weighted
        regulator, `bfc.load_weighted_split`); G P = 0 either way."""
        s = self.scaling
        Gs = G / s
        if weights is None:
            P_scaled = self._eye - Gs.T @ np.linalg.solve(Gs @ Gs.T, Gs)
        else:
            GsW = Gs / weights
            P_scaled = self._eye - GsW.T @ np.linalg.solve(GsW @ Gs.T, Gs)
        return P_scaled * s[None, :] / s[:, None]

    @staticmethod
    def unconstrained(wrenches, P, anchor=None) -> np.ndarray:
        """F_u = (I − P) F_m + P F_a (F_a = 0 without an anchor): the QP's solution when no
        limit binds."""
        F_m = np.asarray(wrenches, float).reshape(-1)
        if anchor is None:
            return F_m - P @ F_m
        return F_m + P @ (np.asarray(anchor, float).reshape(-1) - F_m)

    def satisfies_limits(self, F, min_normal_force, tolerance: float = 0.0) -> bool:
        """Whether the wrenches F (6n,) meet every inequality of the QP: C_i F_i ≤ 0 and
        f_z,i ≥ f_min (one for all, or one per contact), exactly (or within `tolerance`, N)."""
        return bool(np.all(self._limit_rows @ F <= tolerance)
                    and np.all(F[2::6] >= np.asarray(min_normal_force) - tolerance))

    def solve(self, wrenches, positions, rotations, min_normal_force, anchor=None, G=None, weights=None,
              floors_only=False, soft_penalty=0.0):
        """`least_internal_distribution(wrenches, positions, rotations, limits,
        min_normal_force, length, anchor)` of this object's limits and ℓ (DAQP); `G`: the
        poses' `grasp`, if at hand; `weights`: the scaled variables' metric (`projector`).
        `floors_only`: the friction, CoP and yaw rows left out (unbounded), the net wrench
        and the floors f_z ≥ f_min kept: feasible whenever the floors fit the net normal
        force. `soft_penalty` ρ > 0: the limits soft (`_solve_soft`)."""
        F_m = np.asarray(wrenches, float).reshape(-1)
        s = self.scaling
        if G is None:
            G = self.grasp(positions, rotations)
        A = self._A.copy()
        A[:6] = G / s
        net = G @ F_m
        upper = self._upper.copy()
        lower = self._lower.copy()
        upper[:6] = net
        lower[:6] = net
        lower[self._floor_rows] = min_normal_force  # one for all, or one per contact
        if floors_only:
            upper[self._cone_rows] = 1e30
        # In the scaled variables x = S F: ½‖x − S F_a‖² = ½xᵀx − (S F_a)ᵀx + const, DAQP's
        # ½xᵀHx + fᵀx with H = I and f = −S F_a.
        f = self._zero_f if anchor is None else -(s * np.asarray(anchor, float).reshape(-1))
        H = self._H
        if weights is not None:  # ½ Σ w (x − S F_a)²: H = diag(w), f = −w S F_a
            H, f = np.diag(weights), f * weights
        if soft_penalty > 0.0:
            return self._solve_soft(H, f, A, upper, lower, soft_penalty)
        x, _, exitflag, _ = daqp.solve(H, f, A, upper, lower, self._sense.copy())
        if exitflag != 1 or x is None or not np.all(np.isfinite(x)):
            return None
        return np.asarray(x) / s

    def _soft_problem(self):
        """The soft QP's parts that depend only on the limits (`_solve_soft`), built on first
        use: the slack count n_σ, A with a −1 per limit row in the slack columns (its net-wrench
        rows to fill per tick), the Hessian with H = I, the slacks' bounds and the senses."""
        if self._soft is None:
            rows = np.flatnonzero(self._cone_rows)
            n_s = len(rows)
            m, n_x = self._A.shape
            A_s = np.zeros((m, n_s + n_x))
            A_s[:, n_s:] = self._A
            A_s[rows, np.arange(n_s)] = -1.0
            H_s = np.zeros((n_s + n_x,) * 2)
            H_s[:n_s, :n_s] = np.eye(n_s) * SOFT_LIMIT_CURVATURE
            H_s[n_s:, n_s:] = self._H
            sense = np.r_[np.zeros(n_s, dtype=np.int32), self._sense]
            self._soft = (n_s, A_s, H_s, np.full(n_s, 1e30), np.zeros(n_s), sense)
        return self._soft

    def _solve_soft(self, H, f, A, upper, lower, penalty):
        """`solve` with each friction, CoP and yaw row C_r x ≤ σ_r, σ_r ≥ 0, at the cost
        ρ σ_r + ½ ε σ_r² (an exact penalty: where the limits hold with multipliers below ρ
        the solution is the hard one), the net wrench and the floors kept. A strictly convex
        QP whose constraints always have a solution when the floors do: its solution is a
        continuous function of the measured net wrench, through the instants the limits stop
        fitting."""
        n_s, A_template, H_template, slack_upper, slack_lower, sense = self._soft_problem()
        A_s = A_template.copy()
        A_s[:6, n_s:] = A[:6]  # the net-wrench rows of these poses
        H_s = H_template
        if H is not self._H:  # a weighted metric (`projector`'s weights)
            H_s = H_template.copy()
            H_s[n_s:, n_s:] = H
        f_s = np.r_[np.full(n_s, penalty), f]
        # σ ≥ 0 as DAQP's simple bounds (the first variables), then the rows of A.
        z, _, exitflag, _ = daqp.solve(H_s, f_s, A_s, np.r_[slack_upper, upper], np.r_[slack_lower, lower],
                                       sense.copy())
        if exitflag != 1 or z is None or not np.all(np.isfinite(z)):
            return None
        return np.asarray(z[n_s:]) / self.scaling


def least_internal_distribution(wrenches, positions, rotations, limits, min_normal_force: float,
                                length: float = INTERNAL_WRENCH_LENGTH, anchor=None):
    """The wrenches with the same net wrench as `wrenches` and the least internal part that
    keeps every contact inside its limits; None if no such wrenches exist.

        min ‖S (F − F_a)‖²   s.t.   G F = G F_m,   C_i F_i ≤ 0,   f_z,i ≥ f_min      (DAQP)

    S weighs torques as τ/ℓ. Without active limits the solution is (I − P) F_m, the
    net part alone (its internal part is zero in this metric); the limits (C_i: an
    8-facet pyramid inscribed in the friction cone, `friction_facets`, so that
    ‖f_xy‖ ≤ μ f_z, and the CoP and yaw rows of the rectangle's wrench cone,
    `contact_wrench_cone`) add the least internal wrench that brings every contact
    inside. (`InternalDistribution` builds the rows that depend only on the limits once,
    for a caller that solves it at every tick.)

    Args:
        wrenches: (n, 6) or (6n,) measured contact wrenches (f, τ) in their frames.
        positions, rotations: (n, 3), (n, 3, 3) contact frame poses (any common frame).
        limits: per contact (μ, half_x, half_y) of the region to stay in (margins applied).
        min_normal_force: f_min (N), one for all or one per contact.
        anchor: F_a, (n, 6) or (6n,): the internal wrench to keep (without active limits
            the solution is (I − P) F_m + P F_a); None = 0, the least internal wrench.
            A scenario's `split: min_friction` anchors at its static min_friction split.
    """
    return InternalDistribution(limits, length).solve(wrenches, positions, rotations, min_normal_force,
                                                      anchor)
