"""The friction-optimal split of a net wrench over the contacts (a scenario's `split: min_friction`).

Pure numpy and scipy. The balance-force controller's equilibrium wrenches x*
(``bfc.equilibrium.distribute_wrenches``), the internal-force regulator's distribution
and the initial preload split the net wrench by a (weighted) least norm, which is not
friction-optimal: it may lean the contacts on friction where a split with less, or no,
tangential force exists. ``min_friction_split`` finds the split that minimises the
largest friction utilization over the contacts, then the least-norm split among those
(docs/modelling_notes.md §18); ``excess_friction`` measures how much more friction a
given split uses than that.

Conventions (those of ``distribute_wrenches``). Contact i has a frame C_i at position
p_i and rotation R_i in a common frame (the world), z the contact normal from the
environment into the robot (§III-A: each contact has its own frame, its yaw axis
perpendicular to the environment). Its wrench F_i = (f_i, τ_i), force first, is exerted
by the environment on the robot and expressed in C_i, the moment about the frame's
origin: the f_c,l,i, t_c,l,i of the contact law, eqs. (4)–(5). The grasp map of the
reduced model (§III-C: eqs. (8) and (11) with (9)–(10)) sums them about a reference
point c (the CoM), F = (F_1, …, F_n) stacked:

    G F = Σ_i ( R_i f_i ,  (p_i − c) × R_i f_i + R_i τ_i ) = w,

w the net wrench the contacts must produce (at rest w = (−m g, 0), ``static_net_wrench``).
The limits per contact, in C_i:

* CoP in the sole or palm shrunk by s: |τ_x| ≤ s·h_y·f_z, |τ_y| ≤ s·h_x·f_z
  ((h_x, h_y) the half extents, ``half_size``);
* yaw torque |τ_z| ≤ torsion_mu·f_z (as ``distribute_wrenches``; ``torsion_mu``
  defaults to μ·min(h_x, h_y), ``ReducedContact``'s default);
* f_min ≤ f_z ≤ f_max (f_max: by default a squeeze cap of 100 times the net wrench's
  size, see ``UnboundedSqueezeError``).

Friction utilization. Contact i's is ‖f_t,i‖/(μ_i f_z,i), f_t = (f_x, f_y), linearized
by an N-facet pyramid *inscribed* in the cone (an inner approximation; N = 8 by
default): the gauge g_i = max_k (cos θ_k f_x + sin θ_k f_y)/(μ_i cos(π/N)), θ_k = 2πk/N,
lies between ‖f_t‖/μ_i and ‖f_t‖/(μ_i cos(π/N)) (8 facets: within 8.2 %), so u_i =
g_i/f_z,i bounds the true utilization from above and u ≤ 1 keeps the split inside the
true cone. u_i = 0 for an unloaded contact without tangential force, ∞ with one.

The two stages:

1. u* = min_F max_i g_i(F)/f_z,i(F) subject to the limits. A max of ratios: a
   generalized linear-fractional program, quasi-convex (every local minimum is global)
   but not an LP. It is solved exactly by the Dinkelbach-type method of Crouzeix,
   Ferland and Schaible (J. Optim. Theory Appl. 47, 1985; the normalized variant, JOTA
   50, 1986): with λ_k the largest utilization at F_{k−1} and d_i = f_z,i(F_{k−1}), the LP

       min_{F, t} t   s.t.   g_i(F) − λ_k f_z,i(F) ≤ t·d_i (each facet),  the limits

   has t ≤ 0, with t = 0 exactly when λ_k = u*; otherwise its F has every u_i < λ_k.
   The iteration converges superlinearly near u*, about halving u − u* far from it
   (3–11 LPs in the tests). One LP first, min max_i g_i (λ = 0, d_i = 1), answers u* = 0
   (a split without tangential force) and whether the limits can be met at all; the
   start F_0 is the better of its solution and the weighted least-norm split within the
   limits (friction ignored), or, if both have a contact with tangential but no normal
   force, the LP at λ = 1, 2, 4, … with d_i = 1 until t ≤ 0.
2. The unique split: min Σ F_iᵀ diag(weights) F_i (``DEFAULT_WRENCH_WEIGHTS``, as
   ``distribute_wrenches`` weighs tangential forces, normal forces and torques) subject
   to the limits and g_i ≤ u_cap·f_z,i, u_cap = u*(1 + rel_slack) + abs_slack, a QP
   (DAQP). Lexicographic two stages rather than one regularised program: stage 1 is not
   an LP a norm term could be added to, and a regularised u + ρ‖F‖² would trade
   friction for norm by an amount set by ρ. The slack only keeps stage 2 feasible
   against stage 1's solver tolerances; the weights are positive definite, so the split
   is unique.

Solvers. Each LP is small (6n + 1 variables, 6 equalities, n·(N + 6) inequalities and
the f_z bounds). scipy's ``linprog`` (HiGHS) takes about 2 ms per LP here, nearly all of
it Python set-up; DAQP solves the same LP (proximal-point iterations on H = 0, each an
exact dual active-set QP) in 15–120 µs and agrees to 1e-10 in u* on the tests' random
stances. So ``lp_solver="daqp"`` (the default) uses DAQP and has HiGHS confirm any
answer other than "optimal" (infeasible, unbounded, failed), and ``lp_solver="highs"``
uses HiGHS throughout. Timings are in docs/modelling_notes.md §18.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import daqp
import numpy as np

from bfc_drake.bfc.equilibrium import DEFAULT_WRENCH_WEIGHTS
from bfc_drake.bfc.errors import InfeasibleWrenchError
from bfc_drake.bfc.internal_forces import INTERNAL_WRENCH_LENGTH, grasp_matrix
from bfc_drake.math.constants import GRAVITY_VECTOR

__all__ = ["DEFAULT_FACETS", "SplitContact", "FrictionSplit", "UnboundedSqueezeError", "static_net_wrench",
           "friction_utilization", "min_friction_split", "min_friction_utilization", "excess_friction",
           "SPLITS", "SPLIT_WEIGHTS", "min_friction_wrenches"]

DEFAULT_FACETS = 8
SQUEEZE_CAP = 100.0        # default f_max: this times the net wrench's size (N)
_BIG = 1e30
_EPS = 1e-8                # × the net wrench's size: a normal or tangential force below is zero
_MAX_START_LAMBDA = 1e6    # the start's λ is doubled from 1 up to this
_MAX_ITERATIONS = 60       # Dinkelbach steps (one LP each)
_T_TOL = 1e-10             # t > −this (utilization units): λ_k = u*
_REL_STEP = 1e-9           # a step λ_k − λ_{k+1} below this × λ_k: λ_{k+1} = u*
_DAQP_EPS_PROX = 1e-3      # DAQP's proximal weight for the LPs
_DAQP_ETA_PROX = 1e-9      # its proximal iterations' stopping tolerance (the default, 1e-6, stops early)
_DAQP_PRIMAL_TOL = 1e-9    # DAQP's primal feasibility tolerance (its default, 1e-6, is in N here)
_HIGHS_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


class SplitSolverError(RuntimeError):
    """A solver failed on a split that every bound makes finite (neither infeasible nor
    unbounded): the LPs' solver returned no optimum, or the iteration did not converge."""


class UnboundedSqueezeError(ValueError):
    """The least utilization needs a normal force up against the default squeeze cap (half
    of it or more): contacts with opposing normals squeeze each other, lowering the
    utilization as the squeeze grows; give f_max (the largest normal force wanted)."""


@dataclass(frozen=True, eq=False)
class SplitContact:
    """What the split needs of a contact (a ``bfc.model.ReducedContact`` has it too).

    position (3,) and rotation (3, 3) of the contact frame in the common frame (z the
    normal into the robot), mu the friction coefficient, half_size (h_x, h_y) of the
    sole or palm, torsion_mu the yaw limit |τ_z| ≤ torsion_mu·f_z (None: μ·min(h_x, h_y)),
    f_min the contact's least normal force.
    """

    position: np.ndarray
    rotation: np.ndarray
    mu: float
    half_size: tuple[float, float]
    torsion_mu: float | None = None
    f_min: float = 0.0


@dataclass
class FrictionSplit:
    """``min_friction_split``'s result.

    wrenches: (n, 6) per contact (f, τ) in its contact frame, force first.
    u_star: the least largest utilization (stage 1; the pyramid's gauge).
    utilization: (n,) each contact's utilization in `wrenches` (≤ u_star·(1 + rel_slack)
        + abs_slack).
    lp_count: the LPs stage 1 solved.
    least_norm: False if DAQP declined stage 2 and `wrenches` are stage 1's (a split with
        the least utilization, not the least-norm one among them).
    """

    wrenches: np.ndarray
    u_star: float
    utilization: np.ndarray
    lp_count: int
    least_norm: bool = True


@dataclass(frozen=True)
class _Problem:
    """The split's data in arrays, and the rows both stages share."""

    n: int
    G: np.ndarray           # (6, 6n) the grasp map about the reference
    w: np.ndarray           # (6,) the net wrench
    mu: np.ndarray          # (n,)
    tangential: np.ndarray  # (n·N, 6n): the gauge rows' f_x, f_y entries (cos θ_k, sin θ_k)/(μ cos(π/N))
    limits: np.ndarray      # (6n, 6n): the CoP and yaw rows, ≤ 0
    f_lo: np.ndarray        # (n,) f_min
    f_hi: np.ndarray        # (n,) f_max
    capped: np.ndarray      # (n,) bool: f_hi is the default squeeze cap
    facets: int
    eps: float              # a force below this is zero (N)
    A: np.ndarray           # (6 + n·N + 6n + n, 6n + 1): G F = w, the friction rows (λ = 0, no t),
    upper: np.ndarray       #   the limits, f_z; over (F, t); and their bounds
    lower: np.ndarray
    sense: np.ndarray


def static_net_wrench(mass: float, desired=None, gravity=GRAVITY_VECTOR) -> np.ndarray:
    """w = (−m g + f_d, τ_d): the net wrench the contacts must exert on the robot, about the
    CoM, to hold gravity (eq. 11 at rest) and add `desired` = (f_d, τ_d) (world, (6,))."""
    w = np.concatenate([-float(mass) * np.asarray(gravity, float).reshape(3), np.zeros(3)])
    if desired is not None:
        w = w + np.asarray(desired, float).reshape(6)
    return w


def _gauge_directions(facets: int) -> np.ndarray:
    """(N, 2): the inscribed pyramid's facet normals (cos θ_k, sin θ_k) / cos(π/N)."""
    if int(facets) != facets or facets < 3:
        raise ValueError(f"facets must be an integer ≥ 3, got {facets}")
    th = 2 * np.pi * np.arange(int(facets)) / int(facets)
    return np.stack([np.cos(th), np.sin(th)], axis=1) / np.cos(np.pi / int(facets))


def _per_contact(name: str, value, n: int) -> np.ndarray:
    a = np.array(np.broadcast_to(np.asarray(value, float), (n,)), float)
    if np.any(np.isnan(a)):
        raise ValueError(f"{name} must be numbers, got {value}")
    return a


def _problem(contacts, net_wrench, reference, cop_shrink, f_min, f_max, facets) -> _Problem:
    contacts = tuple(contacts)
    n = len(contacts)
    if n == 0:
        raise ValueError("the friction split needs at least one contact")
    if not 0.0 <= cop_shrink <= 1.0:
        raise ValueError(f"cop_shrink must be in [0, 1], got {cop_shrink}")
    pos = np.stack([np.asarray(c.position, float).reshape(3) for c in contacts])
    rot = np.stack([np.asarray(c.rotation, float).reshape(3, 3) for c in contacts])
    mu = np.array([float(c.mu) for c in contacts])
    half = np.array([tuple(map(float, c.half_size)) for c in contacts])
    if np.any(mu <= 0) or np.any(half <= 0):
        raise ValueError("every contact needs mu > 0 and a positive half_size")
    tmu = np.array([mu[i] * half[i].min() if getattr(c, "torsion_mu", None) is None else float(c.torsion_mu)
                    for i, c in enumerate(contacts)])
    w = np.asarray(net_wrench, float).reshape(6)
    if not np.all(np.isfinite(w)):
        raise ValueError(f"the net wrench must be finite, got {w}")
    G = grasp_matrix(pos, rot, reference=np.asarray(reference, float).reshape(3))
    f_lo = _per_contact("f_min", [getattr(c, "f_min", 0.0) for c in contacts] if f_min is None else f_min, n)
    scale = (float(np.linalg.norm(w[:3])) + float(np.linalg.norm(w[3:])) / INTERNAL_WRENCH_LENGTH
             + float(f_lo.sum()) + 1.0)
    f_hi = _per_contact("f_max", np.inf if f_max is None else f_max, n)
    capped = ~np.isfinite(f_hi)
    f_hi[capped] = SQUEEZE_CAP * scale
    if np.any(f_lo < 0) or np.any(f_hi < f_lo):
        raise ValueError(f"need 0 ≤ f_min ≤ f_max, got f_min={f_lo}, f_max={f_hi}")
    dirs = _gauge_directions(facets)
    N = len(dirs)
    tangential = np.zeros((n * N, 6 * n))
    limits = np.zeros((6 * n, 6 * n))
    for i in range(n):
        o = 6 * i
        tangential[i * N:(i + 1) * N, o:o + 2] = dirs / mu[i]
        hx, hy = cop_shrink * half[i]
        for j, (k, lim) in enumerate(((3, hy), (4, hx), (5, tmu[i]))):
            limits[o + 2 * j, o + k], limits[o + 2 * j, o + 2] = 1.0, -lim
            limits[o + 2 * j + 1, o + k], limits[o + 2 * j + 1, o + 2] = -1.0, -lim
    nv, m_in = 6 * n + 1, n * N + 6 * n
    A = np.zeros((6 + m_in + n, nv))
    A[:6, :-1] = G
    A[6:6 + n * N, :-1] = tangential
    A[6 + n * N:6 + m_in, :-1] = limits
    A[6 + m_in + np.arange(n), 6 * np.arange(n) + 2] = 1.0
    upper = np.concatenate([w, np.zeros(m_in), f_hi])
    lower = np.concatenate([w, np.full(m_in, -_BIG), f_lo])
    sense = np.zeros(len(A), dtype=np.int32)
    sense[:6] = 5  # equalities
    return _Problem(n, G, w, mu, tangential, limits, f_lo, f_hi, capped, N, _EPS * scale,
                    A, upper, lower, sense)


def _ratios(g: np.ndarray, fz: np.ndarray, eps: float) -> np.ndarray:
    """u_i = g_i/f_z,i; for |f_z,i| ≤ eps: 0 without tangential force (g_i ≤ eps), else ∞;
    ∞ for f_z,i < −eps (pulled)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        u = g / fz
    small = fz <= eps
    u[small] = np.where((g[small] <= eps) & (fz[small] >= -eps), 0.0, np.inf)
    return u


def _utilization(prob: _Problem, F: np.ndarray) -> np.ndarray:
    """(n,) u_i of the stacked F (6n,)."""
    g = np.maximum((prob.tangential @ F).reshape(prob.n, prob.facets).max(axis=1), 0.0)
    return _ratios(g, F[2::6], prob.eps)


def friction_utilization(wrenches, mu, facets: int | None = DEFAULT_FACETS, eps: float | None = None
                         ) -> np.ndarray:
    """(n,) each contact's friction utilization in `wrenches` ((n, 6), contact frames).

    facets = N: the inscribed N-facet pyramid's gauge over f_z (what the split minimises);
    None: the cone's own ‖f_t‖/(μ f_z). A force below `eps` (N; None: 1e-8 × (1 N + the
    largest contact force)) is zero: 0 for an unloaded contact without tangential force,
    ∞ for one with tangential force or pulled (f_z < 0).
    """
    W = np.asarray(wrenches, float).reshape(-1, 6)
    mu = np.broadcast_to(np.asarray(mu, float), (len(W),))
    if facets is None:
        g = np.hypot(W[:, 0], W[:, 1]) / mu
    else:
        g = np.maximum((W[:, :2] @ _gauge_directions(facets).T).max(axis=1), 0.0) / mu
    if eps is None:
        eps = _EPS * (1.0 + float(np.linalg.norm(W[:, :3], axis=1).max(initial=0.0)))
    return _ratios(g, W[:, 2], eps)


def _rows(prob: _Problem, lam: float, d: np.ndarray | None) -> np.ndarray:
    """prob.A with the friction rows g_i − λ f_z,i − t d_i (d None: no t column; F only)."""
    n, N = prob.n, prob.facets
    A = prob.A.copy()
    A[6 + np.arange(n * N), 6 * np.repeat(np.arange(n), N) + 2] = -lam
    if d is None:
        return A[:, :-1]
    A[6:6 + n * N, -1] = -np.repeat(d, N)
    return A


def _lp_one(prob: _Problem, lam: float, d: np.ndarray, solver: str):
    """min t s.t. g_i − λ f_z,i ≤ t d_i (each facet), the limits, G F = w, by one solver:
    (status, F, t), status "optimal", "infeasible", "unbounded" or "failed"."""
    n = prob.n
    A = _rows(prob, lam, d)
    c = np.zeros(A.shape[1])
    c[-1] = 1.0
    if solver == "highs":
        from scipy.optimize import linprog  # noqa: PLC0415 - only when HiGHS is asked or confirms

        bounds = [(None, None)] * A.shape[1]
        for i in range(n):
            bounds[6 * i + 2] = (prob.f_lo[i], prob.f_hi[i])
        m = len(A) - n
        res = linprog(c, A_ub=A[6:m], b_ub=np.zeros(m - 6), A_eq=A[:6], b_eq=prob.w, bounds=bounds,
                      method="highs", options=_HIGHS_OPTIONS)
        status = {0: "optimal", 2: "infeasible", 3: "unbounded"}.get(res.status, "failed")
        x = res.x
    else:
        # An LP (H = 0): DAQP's proximal-point iterations, each an exact QP solve.
        x, _, flag, _ = daqp.solve(np.zeros((len(c), len(c))), c, A, prob.upper, prob.lower, prob.sense,
                                   eps_prox=_DAQP_EPS_PROX, eta_prox=_DAQP_ETA_PROX,
                                   primal_tol=_DAQP_PRIMAL_TOL)
        status = {1: "optimal", -1: "infeasible", -3: "unbounded"}.get(flag, "failed")
    if status == "optimal" and (x is None or not np.all(np.isfinite(x))):
        status = "failed"
    if status != "optimal":
        return status, None, None
    x = np.asarray(x, float)
    return status, x[:-1], float(x[-1])


def _lp(prob: _Problem, lam: float, d: np.ndarray, solver: str):
    """``_lp_one`` by `solver`; with DAQP, HiGHS confirms (or corrects) any answer but "optimal"."""
    status, F, t = _lp_one(prob, lam, d, solver)
    if status != "optimal" and solver == "daqp":
        solver = f"daqp then highs: daqp {status}, highs"
        status, F, t = _lp_one(prob, lam, d, "highs")
    if status == "infeasible":
        raise InfeasibleWrenchError(
            "no contact wrenches produce the net wrench within the CoP, yaw and normal-force limits "
            f"(net wrench {np.array2string(prob.w, precision=4)}, f_min {prob.f_lo}, f_max {prob.f_hi}); "
            "check the contact placements, half_size, cop_shrink, f_min and f_max")
    if status != "optimal":  # every variable is bounded at a finite λ: a solver's failure
        raise SplitSolverError(f"the friction split's LP at λ = {lam} failed ({solver}: {status})")
    return F, t


def _stage1(prob: _Problem, solver: str, weights):
    """(u*, an F reaching it, the LPs solved): the Dinkelbach-type iteration (module docstring)."""
    ones = np.ones(prob.n)
    F, t = _lp(prob, 0.0, ones, solver)  # min max_i g_i: 0 iff u* = 0
    lp_count = 1
    if t <= prob.eps:
        return 0.0, F, lp_count
    lam = float(_utilization(prob, F).max())
    F_qp = _stage2(prob, None, weights)
    if F_qp is not None and _utilization(prob, F_qp).max() < lam:
        F, lam = F_qp, float(_utilization(prob, F_qp).max())
    lam_start = 1.0
    while lam > lam_start:  # a start with every u_i ≤ lam_start: t ≤ 0 at (lam_start, d = 1)
        F_s, t = _lp(prob, lam_start, ones, solver)
        lp_count += 1
        if t <= 0.0:
            F, lam = F_s, float(_utilization(prob, F_s).max())
            break
        if lam_start >= _MAX_START_LAMBDA:
            raise InfeasibleWrenchError(
                f"the net wrench needs a friction utilization above {_MAX_START_LAMBDA:g}: a contact "
                "must carry tangential force with (almost) no normal force")
        lam_start *= 2.0
    for _ in range(_MAX_ITERATIONS):
        if lam <= 0.0:
            return 0.0, F, lp_count
        fz = F[2::6]
        F_new, t = _lp(prob, lam, np.where(fz > prob.eps, fz, 0.0), solver)
        lp_count += 1
        if t >= -_T_TOL:
            return lam, F, lp_count  # t = 0: λ_k = u*, reached by F_{k−1}
        lam_new = float(_utilization(prob, F_new).max())
        if lam_new >= lam:  # no progress left within the solver's tolerances
            return lam, F, lp_count
        if lam - lam_new <= _REL_STEP * lam:  # converged (superlinearly: the error is below the step)
            return lam_new, F_new, lp_count
        lam, F = lam_new, F_new
    raise SplitSolverError(f"the friction split's Dinkelbach iteration did not converge in "
                       f"{_MAX_ITERATIONS} LPs (last u = {lam})")


def _stage2(prob: _Problem, u_cap: float | None, weights) -> np.ndarray | None:
    """min Fᵀ diag(weights) F s.t. g_i ≤ u_cap f_z,i (no friction rows if u_cap is None),
    the limits, G F = w (DAQP); None if DAQP declines."""
    n, N = prob.n, prob.facets
    wts = np.broadcast_to(np.asarray(DEFAULT_WRENCH_WEIGHTS if weights is None else weights, float),
                          (n, 6)).reshape(-1)
    if np.any(wts <= 0) or not np.all(np.isfinite(wts)):
        raise ValueError("wrench weights must be positive")
    A = _rows(prob, 0.0 if u_cap is None else u_cap, None)
    keep = np.ones(len(A), bool)
    if u_cap is None:
        keep[6:6 + n * N] = False
    x, _, flag, _ = daqp.solve(np.diag(wts), np.zeros(6 * n), A[keep], prob.upper[keep], prob.lower[keep],
                               prob.sense[keep], primal_tol=_DAQP_PRIMAL_TOL)
    if flag != 1 or x is None or not np.all(np.isfinite(x)):
        return None
    return np.asarray(x, float)


def _check_solver(lp_solver: str) -> str:
    if lp_solver not in ("daqp", "highs"):
        raise ValueError(f"lp_solver must be 'daqp' or 'highs', got {lp_solver!r}")
    return lp_solver


def min_friction_split(contacts: Sequence, net_wrench, reference, *, cop_shrink: float = 1.0,
                       f_min=None, f_max=None, facets: int = DEFAULT_FACETS, weights=None,
                       rel_slack: float = 1e-6, abs_slack: float = 1e-9,
                       lp_solver: str = "daqp") -> FrictionSplit:
    """The split of `net_wrench` over `contacts` with the least largest friction utilization,
    and among those the least weighted norm (module docstring; docs/modelling_notes.md §18).

    Args:
        contacts: objects with position, rotation (the contact frame in the common frame,
            z the normal), mu, half_size (h_x, h_y) and optionally torsion_mu and f_min:
            ``SplitContact`` or ``bfc.model.ReducedContact``.
        net_wrench: w (6,) = (force, torque about `reference`), common frame, that the
            contacts exert on the robot (``static_net_wrench`` at rest).
        reference: c (3,), the torque's reference point (the CoM).
        cop_shrink: s ∈ [0, 1]: the CoP stays in the rectangle s·(h_x, h_y).
        f_min: f_z ≥ f_min (scalar or per contact); None = each contact's f_min (or 0).
        f_max: f_z ≤ f_max (scalar or per contact); None = the squeeze cap (SQUEEZE_CAP
            times the net wrench's size ‖f‖ + ‖τ‖/0.1 m + Σ f_min + 1 N).
        facets: N of the inscribed friction pyramid.
        weights: stage 2's per-component weights, (6,) or (n, 6); None =
            ``DEFAULT_WRENCH_WEIGHTS`` (``distribute_wrenches``'s).
        rel_slack, abs_slack: stage 2 keeps every u_i ≤ u*(1 + rel_slack) + abs_slack.
        lp_solver: "daqp" (HiGHS confirms any non-optimal answer) or "highs".

    Raises:
        InfeasibleWrenchError: no split produces the net wrench within the CoP, yaw and
            normal-force limits (e.g. the net wrench pulls a contact off), or only with
            tangential force on an unloaded contact.
        UnboundedSqueezeError: the least utilization needs a normal force at the default
            squeeze cap (contacts squeezing each other); give f_max.
    """
    prob = _problem(contacts, net_wrench, reference, cop_shrink, f_min, f_max, facets)
    u_star, F1, lp_count = _stage1(prob, _check_solver(lp_solver), weights)
    F = _stage2(prob, u_star * (1.0 + rel_slack) + abs_slack, weights)
    least_norm = F is not None
    if F is None:
        F = F1
    if np.any(prob.capped & (F[2::6] >= 0.5 * prob.f_hi)):
        raise UnboundedSqueezeError(
            f"the least friction utilization ({u_star:.4g}) needs a normal force of "
            f"{F[2::6].max():.4g} N, up against the squeeze cap ({prob.f_hi[prob.capped].max():.4g} N): "
            "contacts with opposing normals squeeze each other; give f_max")
    return FrictionSplit(F.reshape(prob.n, 6), u_star, _utilization(prob, F), lp_count, least_norm)


def min_friction_utilization(contacts: Sequence, net_wrench, reference, **kwargs) -> float:
    """u* of ``min_friction_split`` (same arguments and errors)."""
    return min_friction_split(contacts, net_wrench, reference, **kwargs).u_star


def excess_friction(wrenches, contacts: Sequence, reference, *, cop_shrink: float = 1.0, f_min=None,
                    f_max=None, facets: int = DEFAULT_FACETS, lp_solver: str = "daqp") -> float:
    """The largest friction utilization of `wrenches` ((n, 6), contact frames) minus the
    min_friction split's for their own net wrench G F about `reference`: "the excess
    friction over the min_friction split".

    Both are the N-facet pyramid's gauge, so the min_friction split's own excess is 0
    (to rel_slack) and a split within the limits has excess ≥ 0; ∞ if a contact of
    `wrenches` carries tangential force without normal force. Raises as
    ``min_friction_split`` when no split of that net wrench meets the limits.
    """
    contacts = tuple(contacts)
    W = np.asarray(wrenches, float).reshape(len(contacts), 6)
    prob = _problem(contacts, np.zeros(6), reference, cop_shrink, f_min, f_max, facets)
    u_given = float(friction_utilization(W, prob.mu, facets).max())
    return u_given - min_friction_utilization(contacts, prob.G @ W.reshape(-1), reference,
                                              cop_shrink=cop_shrink, f_min=f_min, f_max=f_max,
                                              facets=facets, lp_solver=lp_solver)


SPLITS = ("least_norm", "min_friction")
# Stage 2's weights for a scenario's min_friction split: the internal-force metric's
# (bfc.internal_forces: torques weighed as τ/ℓ), so that among the friction-optimal
# splits the one with the least internal wrench is taken, as the least_norm regulator's.
SPLIT_WEIGHTS = (1.0, 1.0, 1.0) + (1.0 / INTERNAL_WRENCH_LENGTH ** 2,) * 3


def min_friction_wrenches(mass: float, com, positions, rotations, mu, half_sizes, *, cop_margin: float,
                          min_normal_force: float, desired=None, gravity=GRAVITY_VECTOR,
                          lp_solver: str = "daqp") -> np.ndarray:
    """The `split: min_friction` wrenches (n, 6) that hold the robot still at `com`.

    The scenario's one split, as the BFC's x* (eq. 14's desired wrenches), the initial
    preload and the internal-force regulator use it: ``min_friction_split`` of the static
    net wrench (``static_net_wrench(mass, desired)``) about the CoM over the contacts
    (positions (n, 3), rotations (n, 3, 3), friction mu (n,), sole or palm half_sizes
    (n, 2)), each CoP region shrunk by `cop_margin` on every side (m, at least 1 mm of
    half size left) and f_z ≥ `min_normal_force`: ``internal_forces.split_region_margin`` and
    ``min_normal_force`` (``InternalForceConfig``); among the friction-optimal splits the
    least ``SPLIT_WEIGHTS`` norm (the least internal wrench). Raises as
    ``min_friction_split``.
    """
    n = len(positions)
    mu = np.broadcast_to(np.asarray(mu, float), (n,))
    contacts = [SplitContact(np.asarray(positions[i], float), np.asarray(rotations[i], float), float(mu[i]),
                             tuple(max(h - cop_margin, 1e-3) for h in map(float, half_sizes[i])),
                             f_min=float(min_normal_force))
                for i in range(n)]
    return min_friction_split(contacts, static_net_wrench(mass, desired, gravity), np.asarray(com, float),
                              weights=SPLIT_WEIGHTS, lp_solver=lp_solver).wrenches
