"""One interface to the convex QP solvers the horizon MPC is measured on.

    min ½ xᵀ H x + fᵀ x   s.t.   lower ≤ A x ≤ upper,   x_lower ≤ x ≤ x_upper

(rows with lower = upper are equalities; ±inf or |b| ≥ 1e20 means no bound). Solvers:
`daqp` (dense active set, condensed problems), `osqp` (ADMM, sparse), `clarabel`
(interior point, sparse), `piqp` (proximal interior point, sparse or dense), `proxsuite`
(proximal augmented Lagrangian, dense). A `QpSolver` is set up once for the problem's
matrices and then solved for new vectors (the MPC changes only its right-hand side);
a warm start is an explicit previous solution, never state kept between calls
(`warm_start=None`: none). Pure numpy/scipy plus the solvers' own Python packages,
imported when first used.

`RowGenerationLdp` solves the QPs whose rows each carry at most one private slack (the
horizon MPC's) by DAQP on the rows that matter only, the same optimum as DAQP on all.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["QpProblem", "QpResult", "QpSolver", "RowGenerationLdp", "SOLVERS", "solve_qp"]

SOLVERS = ("daqp", "osqp", "clarabel", "piqp", "proxsuite")
_INF = 1e20


@dataclass
class QpProblem:
    """The data of one QP (matrices dense ndarrays or scipy sparse)."""

    H: object
    f: np.ndarray
    A: object
    lower: np.ndarray
    upper: np.ndarray
    x_lower: np.ndarray
    x_upper: np.ndarray

    @property
    def n(self) -> int:
        return self.H.shape[0]


@dataclass
class QpResult:
    """x (None on failure), ok, the solver's exit code and message, iterations, seconds;
    `active`: `RowGenerationLdp`'s working set at the solution (its next warm start)."""

    x: np.ndarray | None
    ok: bool
    exitflag: int
    message: str
    iterations: int
    solve_time: float
    active: np.ndarray | None = None


def _dense(M) -> np.ndarray:
    return M.toarray() if sp.issparse(M) else np.asarray(M, float)


def _csc(M) -> sp.csc_matrix:
    return sp.csc_matrix(M)


def _clip(b) -> np.ndarray:
    return np.clip(np.asarray(b, float), -_INF, _INF)


def _inf(b) -> np.ndarray:
    """No bound as ±inf (the interior-point solvers' convention)."""
    b = np.asarray(b, float).copy()
    b[b >= _INF] = np.inf
    b[b <= -_INF] = -np.inf
    return b


class QpSolver:
    """`name`'s workspace for `problem`'s matrices; `solve(problem)` for its vectors."""

    def __init__(self, name: str, problem: QpProblem, tol: float = 1e-8, max_iter: int = 10_000,
                 time_limit: float = 0.0):
        if name not in SOLVERS:
            raise ValueError(f"unknown QP solver '{name}', allowed: {list(SOLVERS)}")
        self.name, self.tol, self.max_iter, self.time_limit = name, tol, max_iter, time_limit
        self._setup = getattr(self, f"_setup_{name}")
        self._solve = getattr(self, f"_solve_{name}")
        self._workspace = None
        self._problem = problem

    def solve(self, problem: QpProblem | None = None, warm_start=None) -> QpResult:
        problem = self._problem if problem is None else problem
        t0 = time.perf_counter()
        try:
            if self._workspace is None:
                self._workspace = self._setup(problem)
            x, ok, flag, msg, it = self._solve(problem, warm_start)
        except (ValueError, RuntimeError, np.linalg.LinAlgError) as e:
            return QpResult(None, False, -100, f"{type(e).__name__}: {e}", 0, time.perf_counter() - t0)
        dt = time.perf_counter() - t0
        if ok and (x is None or not np.all(np.isfinite(x))):
            ok, msg = False, "non-finite solution"
        return QpResult(np.asarray(x, float) if ok else None, ok, int(flag), msg, int(it), dt)

    # ------------------------------------------------------------------ daqp (dense)
    def _setup_daqp(self, p):
        return {"H": _dense(p.H), "A": _dense(p.A)}

    def _solve_daqp(self, p, warm):
        import daqp

        w = self._workspace
        upper = np.concatenate([_clip(p.x_upper), _clip(p.upper)])
        lower = np.concatenate([_clip(p.x_lower), _clip(p.lower)])
        sense = np.zeros(upper.size, dtype=np.int32)
        sense[upper == lower] = 5
        kw = {"iter_limit": self.max_iter}
        if warm is not None:
            kw["primal_start"] = np.asarray(warm, float)
        x, _, flag, info = daqp.solve(w["H"], np.asarray(p.f, float), w["A"], upper, lower, sense, **kw)
        return x, flag == 1, flag, f"daqp exitflag {flag}", info.get("iterations", 0)

    # ------------------------------------------------------------------ osqp
    def _stacked(self, p):
        return sp.vstack([_csc(p.A), sp.identity(p.n, format="csc")]).tocsc()

    def _setup_osqp(self, p):
        import osqp

        solver = osqp.OSQP()
        settings = dict(verbose=False, eps_abs=self.tol, eps_rel=self.tol, max_iter=self.max_iter,
                        polishing=True, warm_starting=True)
        if self.time_limit > 0:
            settings["time_limit"] = self.time_limit
        solver.setup(sp.triu(_csc(p.H)).tocsc(), np.asarray(p.f, float), self._stacked(p),
                     np.concatenate([_clip(p.lower), _clip(p.x_lower)]),
                     np.concatenate([_clip(p.upper), _clip(p.x_upper)]), **settings)
        return solver

    def _solve_osqp(self, p, warm):
        import osqp

        s = self._workspace
        s.update(q=np.asarray(p.f, float), l=np.concatenate([_clip(p.lower), _clip(p.x_lower)]),
                 u=np.concatenate([_clip(p.upper), _clip(p.x_upper)]))
        # No iterate carried over from an earlier call: a cold start unless one is given.
        s.warm_start(x=np.zeros(p.n) if warm is None else np.asarray(warm, float))
        r = s.solve(raise_error=False)
        ok = r.info.status_val == osqp.SolverStatus.OSQP_SOLVED
        return r.x, ok, r.info.status_val, r.info.status, r.info.iter

    # ------------------------------------------------------------------ clarabel
    def _cone_data(self, p):
        """Ax + s = b, s in (zero cone for equalities, non-negative cone for the rest)."""
        A = _csc(p.A)
        eye = sp.identity(p.n, format="csc")
        lo, up = np.asarray(p.lower, float), np.asarray(p.upper, float)
        xlo, xup = np.asarray(p.x_lower, float), np.asarray(p.x_upper, float)
        eq = np.isfinite(lo) & (lo == up)
        rows, rhs, n_eq = [], [], int(eq.sum())
        rows.append(A[np.nonzero(eq)[0]])
        rhs.append(up[eq])
        for M, b, sign in ((A, up, 1.0), (A, lo, -1.0), (eye, xup, 1.0), (eye, xlo, -1.0)):
            keep = np.abs(b) < _INF
            if M is A:
                keep &= ~eq
            idx = np.nonzero(keep)[0]
            rows.append(sign * M[idx])
            rhs.append(sign * b[idx])
        return sp.vstack(rows).tocsc(), np.concatenate(rhs), n_eq

    def _setup_clarabel(self, p):
        return True  # Clarabel's solver is built at each solve, from that solve's cone data

    def _solve_clarabel(self, p, warm):
        import clarabel

        Ac, b, n_eq = self._cone_data(p)
        cones = ([clarabel.ZeroConeT(n_eq)] if n_eq else []) + [clarabel.NonnegativeConeT(b.size - n_eq)]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = self.tol
        settings.max_iter = min(self.max_iter, 200)
        if self.time_limit > 0:
            settings.time_limit = self.time_limit
        solver = clarabel.DefaultSolver(sp.triu(_csc(p.H)).tocsc(), np.asarray(p.f, float), Ac, b, cones,
                                        settings)
        r = solver.solve()
        status = str(r.status)
        ok = status == "Solved"
        return np.asarray(r.x), ok, 1 if ok else -1, status, r.iterations

    # ------------------------------------------------------------------ piqp
    def _piqp_parts(self, p):
        lo, up = np.asarray(p.lower, float), np.asarray(p.upper, float)
        eq = np.isfinite(lo) & (lo == up)
        return eq, _csc(p.A)[np.nonzero(eq)[0]], _csc(p.A)[np.nonzero(~eq)[0]], up[eq], lo[~eq], up[~eq]

    def _setup_piqp(self, p):
        import piqp

        sparse = sp.issparse(p.A)
        solver = piqp.SparseSolver() if sparse else piqp.DenseSolver()
        solver.settings.verbose = False
        solver.settings.eps_abs = solver.settings.eps_rel = self.tol
        solver.settings.max_iter = min(self.max_iter, 250)
        eq, Aeq, G, beq, hl, hu = self._piqp_parts(p)
        conv = (lambda M: M.tocsc()) if sparse else (lambda M: M.toarray())
        H = _csc(p.H) if sparse else _dense(p.H)
        solver.setup(H, np.asarray(p.f, float), conv(Aeq), beq, conv(G), _inf(hl), _inf(hu),
                     _inf(p.x_lower), _inf(p.x_upper))
        return solver

    def _solve_piqp(self, p, warm):
        import piqp

        s = self._workspace
        eq, _, _, beq, hl, hu = self._piqp_parts(p)
        s.update(c=np.asarray(p.f, float), b=beq, h_l=_inf(hl), h_u=_inf(hu),
                 x_l=_inf(p.x_lower), x_u=_inf(p.x_upper))
        status = s.solve()
        ok = status == piqp.PIQP_SOLVED
        return np.asarray(s.result.x), ok, int(ok) or -1, str(status), s.result.info.iter

    # ------------------------------------------------------------------ proxsuite (dense)
    def _prox_parts(self, p):
        A = _dense(p.A)
        lo, up = np.asarray(p.lower, float), np.asarray(p.upper, float)
        eq = np.isfinite(lo) & (lo == up)
        return A[eq], up[eq], A[~eq], _clip(lo[~eq]), _clip(up[~eq])

    def _setup_proxsuite(self, p):
        import proxsuite

        Aeq, beq, C, lo, up = self._prox_parts(p)
        qp = proxsuite.proxqp.dense.QP(p.n, Aeq.shape[0], C.shape[0], True)
        qp.settings.eps_abs = self.tol
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.max_iter
        qp.settings.verbose = False
        qp.init(_dense(p.H), np.asarray(p.f, float), Aeq if Aeq.size else None, beq if beq.size else None,
                C, lo, up, _clip(p.x_lower), _clip(p.x_upper))
        return qp

    def _solve_proxsuite(self, p, warm):
        import proxsuite

        qp = self._workspace
        _, beq, _, lo, up = self._prox_parts(p)
        qp.update(g=np.asarray(p.f, float), b=beq if beq.size else None, l=lo, u=up,
                  l_box=_clip(p.x_lower), u_box=_clip(p.x_upper), update_preconditioner=False)
        if warm is None:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            qp.solve()
        else:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
            qp.solve(np.asarray(warm, float), None, None)
        status = qp.results.info.status
        ok = status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        return np.asarray(qp.results.x), ok, int(ok) or -1, str(status), qp.results.info.iter


class RowGenerationLdp:
    """DAQP on a QP with slacks private to its rows, over the rows that matter only.

        min ½ xᵀ H x + fᵀ x   s.t.   A x ≤ b,   x_lower ≤ x ≤ x_upper,   x = (y, s),

    with H block diagonal between the shared variables y (the first `n_shared`) and the
    slacks s, diagonal over s, and every row of A touching at most one slack; each slack's
    cost grows from its lower bound (H_jj s_lo,j + f_j ≥ 0), so that a slack none of the
    kept rows touches sits at that bound. Only A's right-hand side b changes between solves.

    Why: the horizon MPC's rows (nodes × contacts × 13) are mostly far from active, and a
    dual active-set iteration costs about rows × variables (it checks every row's primal
    feasibility): on scenario (a)'s 650 rows and 246 variables DAQP takes 1.5–3 ms for
    ~20 iterations, and after a plan v = 0 it starts from an empty working set and adds
    the slack bounds (150) one iteration each.

    How (constraint generation, exact): the problem is written once as an LDP,
    u = R x + R⁻ᵀ f with H = RᵀR, min ½‖u‖² s.t. M u ≤ b + d₀ (M = A R⁻¹, d₀ = M R⁻ᵀ f),
    a constant transformation. A solve keeps a working set W of rows (first the rows
    violated at y = 0, and those active at the warm start or, without its working set,
    violated or nearly met at its y), solves the LDP restricted to W and to the slacks W
    touches (the others at their lower bound) with DAQP, the slacks' bounds starting
    active and the last round's (or the warm start's) active set carried over, then
    checks every row at that point. A relaxation's optimum that satisfies every row is the
    full problem's (its KKT conditions hold with zero multipliers on the rows outside W
    and, for a slack outside, the multiplier H_jj s_lo,j + f_j ≥ 0 on its bound), so it
    stops there; else it adds the violated rows and solves again. The tolerance is DAQP's
    own, `primal_tol` on each row normalized in the LDP's metric, so the result is the
    optimum DAQP on the full problem finds, to its tolerances (not bit for bit: another
    sequence of active sets).

    Bounded: each round adds a row, and the rounds share one budget of DAQP iterations
    (`max_iter`); past it, or if DAQP fails, the result is not ok (the caller's fallback).
    """

    def __init__(self, H, f, A, x_lower, x_upper, n_shared: int, primal_tol: float = 1e-6):
        """Raises ValueError if the problem lacks the structure above."""
        H, A = _dense(H), _dense(A)
        f = np.asarray(f, float)
        lo, up = np.asarray(x_lower, float), np.asarray(x_upper, float)
        n, k = H.shape[0], int(n_shared)
        Hy, Hs = H[:k, :k], H[k:, k:]
        if np.any(H[:k, k:]) or np.any(H[k:, :k]) or np.any(Hs - np.diag(np.diag(Hs))):
            raise ValueError("H must be block diagonal (shared, slacks) and diagonal over the slacks")
        As = A[:, k:]
        per_row = np.count_nonzero(As, axis=1)
        if np.any(per_row > 1):
            raise ValueError("a row touches more than one slack")
        h = np.diag(Hs)
        if not (np.all(h > 0) and np.all(np.isfinite(lo[k:])) and np.all(h * lo[k:] + f[k:] >= 0)):
            raise ValueError("every slack needs a finite lower bound where its cost grows")
        self.n, self.n_shared, self.primal_tol = n, k, primal_tol
        self.n_rows = A.shape[0]
        self.A_y = np.ascontiguousarray(A[:, :k])
        self.row_slack = np.where(per_row > 0, np.argmax(As != 0, axis=1), -1)
        self.row_coef = As[np.arange(A.shape[0]), np.maximum(self.row_slack, 0)] * (per_row > 0)
        # The LDP of the shared variables: Hy = R_yᵀ R_y, u_y = R_y y + v_y.
        self.diagonal = not np.any(Hy - np.diag(np.diag(Hy)))
        if self.diagonal:
            r_y = np.sqrt(np.diag(Hy))
            self._Rinv_y = None
            v_y = f[:k] / r_y
            self.M_y = self.A_y / r_y
            self._u_lo_y, self._u_hi_y = _clip(r_y * lo[:k] + v_y), _clip(r_y * up[:k] + v_y)
            self._r_y = r_y
        else:
            R_y = np.linalg.cholesky(Hy).T
            self._Rinv_y = np.linalg.solve(R_y, np.eye(k))
            v_y = np.linalg.solve(R_y.T, f[:k])
            self.M_y = self.A_y @ self._Rinv_y
            shift = self._Rinv_y @ v_y
            self._box_lo, self._box_hi = _clip(lo[:k] + shift), _clip(up[:k] + shift)
        self._v_y = v_y
        # The slacks: u_s = r_s s + v_s.
        r_s = np.sqrt(h)
        self._r_s, self._v_s = r_s, f[k:] / r_s
        self._u_lo_s, self._u_hi_s = _clip(r_s * lo[k:] + self._v_s), _clip(r_s * up[k:] + self._v_s)
        self._s_lo = lo[k:]
        coef_u = np.where(self.row_slack >= 0, self.row_coef / r_s[np.maximum(self.row_slack, 0)], 0.0)
        self._coef_u = coef_u
        self._d0 = self.M_y @ v_y + coef_u * self._v_s[np.maximum(self.row_slack, 0)]
        # x at the slacks' bounds: A's slack part there, b − that is the rows' room at y.
        self._slack_floor = self.row_coef * self._s_lo[np.maximum(self.row_slack, 0)]
        self._slack_floor_nonzero = bool(np.any(self._slack_floor))
        self._shared_ids = np.arange(k)
        norm2 = np.einsum("ij,ij->i", self.M_y, self.M_y) + coef_u ** 2
        self._row_tol = primal_tol * np.sqrt(norm2)

    @property
    def n_constraints(self) -> int:
        """The size of a working set (`QpResult.active`): the variables' bounds, the box
        rows of a non-diagonal R over y, A's rows."""
        return self.n + self.n_shared + self.n_rows

    def solve(self, b, warm_y=None, warm_active=None, max_iter: int = 10_000) -> QpResult:
        """x = (y, s) at the right-hand side b (rows,). Warm start: `warm_y`, a previous
        solution's y (the rows it violates or nearly meets start the working set), and
        `warm_active`, that solution's `QpResult.active` (its active rows and bounds start
        active). The result's `active` holds, per constraint, −1 (not in any round's
        problem), 0 (inactive) or DAQP's sense flags 1 (active at its upper bound) and 3
        (at its lower bound)."""
        import daqp

        t0 = time.perf_counter()
        k, n = self.n_shared, self.n
        b = np.asarray(b, float)
        slack_of = np.maximum(self.row_slack, 0)
        room = b - self._slack_floor if self._slack_floor_nonzero else b  # at y = 0, slacks at their bounds
        start = room < 0.0
        if warm_active is not None:
            state = np.asarray(warm_active).astype(np.intc)
            start |= state[n + k:] > 0
        else:
            state = np.full(self.n_constraints, -1, dtype=np.intc)
            if warm_y is not None:
                start |= self.A_y @ np.asarray(warm_y, float) >= room - self._row_tol
        rows = np.flatnonzero(start & (room < _INF))
        iterations, y, s = 0, np.zeros(k), self._s_lo.copy()
        while True:
            if rows.size:
                row_slack = self.row_slack[rows]
                with_slack = np.flatnonzero(row_slack >= 0)
                used = np.zeros(n - k, dtype=bool)
                used[row_slack[with_slack]] = True
                slacks = np.flatnonzero(used)
                ns = slacks.size
                local = np.searchsorted(slacks, row_slack[with_slack])
                M = np.zeros((rows.size, k + ns))
                M[:, :k] = self.M_y[rows]
                M[with_slack, k + local] = self._coef_u[rows[with_slack]]
                row_ids = n + k + rows
                d = b[rows] + self._d0[rows]
                if self.diagonal:
                    bu = np.concatenate([self._u_hi_y, self._u_hi_s[slacks], d])
                    bl = np.concatenate([self._u_lo_y, self._u_lo_s[slacks], np.full(rows.size, -_INF)])
                    ids = np.concatenate([self._shared_ids, k + slacks, row_ids])
                    slack_pos = k + np.arange(ns)
                else:
                    # DAQP's simple bounds come first: the slacks first, y's box as rows.
                    M = np.vstack([np.hstack([np.zeros((k, ns)), self._Rinv_y]),
                                   np.hstack([M[:, k:], M[:, :k]])])
                    bu = np.concatenate([self._u_hi_s[slacks], self._box_hi, d])
                    bl = np.concatenate([self._u_lo_s[slacks], self._box_lo, np.full(rows.size, -_INF)])
                    ids = np.concatenate([k + slacks, n + self._shared_ids, row_ids])
                    slack_pos = np.arange(ns)
                sense = state[ids]
                fresh = sense < 0
                sense[fresh] = 0
                sense[slack_pos[fresh[slack_pos]]] = 3  # a new slack starts at its bound
                x, _, flag, info = daqp.solve(None, None, M, bu, bl, sense,
                                              iter_limit=max(1, max_iter - iterations))
                iterations += int(info.get("iterations", 0))
                if flag != 1 or x is None or not np.all(np.isfinite(x)):
                    return QpResult(None, False, int(flag), f"daqp exitflag {flag} (row generation, "
                                    f"{rows.size} rows)", iterations, time.perf_counter() - t0)
                lam = info["lam"]
                state[ids] = np.where(lam > 0.0, 1, np.where(lam < 0.0, 3, 0))
                if self.diagonal:
                    y = (x[:k] - self._v_y) / self._r_y
                    u_s = x[k:]
                else:
                    y = self._Rinv_y @ (x[ns:] - self._v_y)
                    u_s = x[:ns]
                s = self._s_lo.copy()
                s[slacks] = (u_s - self._v_s[slacks]) / self._r_s[slacks]
            residual = self.A_y @ y + self.row_coef * s[slack_of] - b
            violated = residual > self._row_tol
            violated[rows] = False
            if not violated.any():
                break
            if iterations >= max_iter:
                return QpResult(None, False, -2, "the iteration budget ran out (row generation)",
                                iterations, time.perf_counter() - t0)
            rows = np.union1d(rows, np.flatnonzero(violated))
        return QpResult(np.concatenate([y, s]), True, 1, "daqp exitflag 1 (row generation)",
                        max(iterations, 1), time.perf_counter() - t0, active=state)


def solve_qp(problem: QpProblem, solver: str = "daqp", warm_start=None, **settings) -> QpResult:
    """Set up `solver` for `problem` and solve it once."""
    return QpSolver(solver, problem, **settings).solve(problem, warm_start)
