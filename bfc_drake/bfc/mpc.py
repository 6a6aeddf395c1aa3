"""A balance-force controller constrained over a horizon (paper §VI, its [24]).

The paper's BFC is the LQR u = u* − K y^Δ on the blended model ẏ = A_y y + B_y u^Δ
(eqs. 20–22), with the cost J = ∫₀^∞ yᵀQy + u^Δᵀ P u^Δ dt. This module is the linear
MPC around it in the "closed-loop paradigm" (dual mode): the LQR stays in the loop and
the MPC chooses a correction v, piecewise constant over N nodes of h seconds and zero
after them,

    u^Δ(t) = −K y(t) + v(t).

The cost is the LQR's own. With the continuous Riccati equation
A_yᵀS + S A_y − S B_y P⁻¹ B_yᵀ S + Q = 0 and K = P⁻¹ B_yᵀ S, along any trajectory
d/dt (yᵀSy) = −yᵀQy − u^Δᵀ P u^Δ + vᵀPv, so that over the horizon T = N h

    ∫₀ᵀ (yᵀQy + u^Δᵀ P u^Δ) dt + y(T)ᵀ S y(T) = y(0)ᵀ S y(0) + ∫₀ᵀ vᵀ P v dt:

the terminal cost is the LQR's Riccati matrix S, which prices the LQR tail after T
exactly, and the MPC's cost is Σ_k h v_kᵀ P v_k (a constant aside). Without an active
constraint the optimum is v = 0: the MPC's first move is the paper's u = u* − K y^Δ,
the paper's BFC is its special case. `tests/test_mpc.py` checks the identity against
the cost integrated along the trajectory (Van Loan), not only v = 0.

Prediction. With the node period h, exactly discretized with v held (zero-order hold),
y_{j+1} = Φ y_j + Γ v_j, Φ = e^{(A_y − B_y K) h}, Γ = ∫₀ʰ e^{(A_y − B_y K) s} ds B_y. Move
blocking (`blocks`: nodes per move) holds v over several nodes, fewer variables for the
same horizon. The wrenches are anchored on the F/T reading w_0, as the constrained
BFC's (`bfc.constrained`): w_j = w_0 + C_y (y_j − y_0), C_y = ∂w/∂y^Δ.

Constraints at every node j = 1…N and contact, on w_j (`bfc.constrained.constraint_rows`:
f_z ≥ f_min, the friction pyramid with its margin, the CoP in the shrunk sole or palm),
each row scaled to newtons (the CoP rows divided by their lever). They are soft: a slack
s ≥ 0 (N) per node, contact and kind of row (`SLACK_KINDS`: the normal force, the
friction pyramid, the CoP rectangle) relaxes those rows, at a cost ρ₁ s + ½ ρ₂ s², so
the QP is always feasible and a relaxed friction row never relaxes f_min; the L1 term
makes the relaxation exact (s = 0 whenever a feasible v within the bounds exists) for
ρ₁ above the constraints' multipliers.
|v| ≤ v_max bounds the correction.

The QP in the condensed variables x = (V, s):

    min ½ xᵀ H x + fᵀ x   s.t.   A_V V − E s ≤ b(w_0, y_0),   |V| ≤ v_max,   s ≥ 0,

H and A constant, b affine in (w_0, y_0); `sparse_form` gives the same problem with the
states as variables and the dynamics as equalities, for the sparse solvers. DAQP solves it
by row generation (`math.qp_solvers.RowGenerationLdp`): every row carries one private
slack, and at a solution a handful of the nodes × contacts × 13 rows are active, so DAQP
runs on the rows violated or active so far and the slacks they touch, and the other rows
are checked at its solution (the same optimum as DAQP on every row, to DAQP's
tolerances, at a fraction of its time: an iteration on all the rows checks them all).

Along a moving reference (`systems.tracking_horizon_balance_force`) y^Δ is the
error about x*(t), z*(t) and the wrenches predicted at the nodes add the reference's own
change over the horizon, w_j = w_0 + Δw*_j + C_y (y_j − y_0), Δw*_j = w*(t + t_j) − w*(t):
only b moves (`HorizonQp.rhs`'s `wrench_increments`, −D̂ Δw*_j on node j's rows); the
prediction (Φ, Γ, C_y) stays the static design's.
Pure numpy; solvers through `bfc_drake.math.qp_solvers`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from bfc_drake.bfc.constrained import WrenchLimits, constraint_rows, discretize, wrench_jacobian
from bfc_drake.bfc.design import BalanceForceGains
from bfc_drake.math.lqr import continuous_lqr
from bfc_drake.math.qp_solvers import QpProblem, RowGenerationLdp, solve_qp

__all__ = [
    "MpcLayout", "HorizonPrediction", "HorizonQp", "MpcSolution", "riccati_matrix",
    "horizon_prediction", "build_horizon_qp", "trajectory_cost", "scaled_constraint_rows",
]

BIG = 1e30
SLACK_KINDS = ("normal", "friction", "cop")


@dataclass(frozen=True)
class MpcLayout:
    """The horizon: `node_period` h (s) and `blocks`, the nodes each move holds v over."""

    node_period: float
    blocks: tuple[int, ...]

    def __post_init__(self):
        if not self.node_period > 0:
            raise ValueError(f"node_period must be positive, got {self.node_period}")
        if not self.blocks or any(int(b) != b or b < 1 for b in self.blocks):
            raise ValueError(f"blocks must be positive integers, got {self.blocks}")

    @classmethod
    def uniform(cls, node_period: float, nodes: int, moves: int | None = None) -> MpcLayout:
        """`nodes` nodes in `moves` blocks (default one a node), the later blocks longer."""
        moves = nodes if moves is None else moves
        if not 1 <= moves <= nodes:
            raise ValueError(f"need 1 <= moves <= nodes, got {moves} and {nodes}")
        edges = np.unique(np.round(np.linspace(0, nodes, moves + 1)).astype(int))
        return cls(node_period, tuple(int(b) for b in np.diff(edges)))

    @property
    def nodes(self) -> int:
        return int(sum(self.blocks))

    @property
    def horizon(self) -> float:
        return self.nodes * self.node_period

    def node_block(self) -> np.ndarray:
        """(nodes,) the move block of each node."""
        return np.repeat(np.arange(len(self.blocks)), self.blocks)


def riccati_matrix(gains: BalanceForceGains) -> np.ndarray:
    """S of the continuous Riccati equation of the BFC's LQR (eq. 22), the terminal cost."""
    K, S = continuous_lqr(gains.A_y, gains.B_y, gains.Q, gains.P)
    if not np.allclose(K, gains.K, rtol=1e-8, atol=1e-10 * max(1.0, np.abs(gains.K).max())):
        raise ValueError("the gains' K is not the LQR of their (A_y, B_y, Q, P)")
    return S


@dataclass
class HorizonPrediction:
    """y_j = Y0[j] y_0 + Yv[j] V (j = 1…N, row j−1), w_j = w_0 + C_y (y_j − y_0)."""

    layout: MpcLayout
    times: np.ndarray       # (N,) s after now
    Phi: np.ndarray         # (ny, ny) closed loop over one node
    Gamma: np.ndarray       # (ny, m)
    Y0: np.ndarray          # (N, ny, ny)
    Yv: np.ndarray          # (N, ny, nb·m)
    C_y: np.ndarray         # (6n, ny)

    def states(self, y0, V) -> np.ndarray:
        """(N, ny) predicted y^Δ at the nodes."""
        return self.Y0 @ np.asarray(y0, float) + self.Yv @ np.asarray(V, float).reshape(-1)

    def wrenches(self, w0, y0, V) -> np.ndarray:
        """(N, n, 6) predicted contact-frame wrenches at the nodes."""
        y0 = np.asarray(y0, float)
        w = np.asarray(w0, float).reshape(-1)[None] + (self.states(y0, V) - y0) @ self.C_y.T
        return w.reshape(len(self.times), -1, 6)


def horizon_prediction(gains: BalanceForceGains, layout: MpcLayout) -> HorizonPrediction:
    """The condensed prediction of the module docstring (exact zero-order hold per node)."""
    Acl = gains.A_y - gains.B_y @ gains.K
    Phi, Gam = discretize(Acl, gains.B_y, layout.node_period)
    ny, m = Gam.shape
    N, nb = layout.nodes, len(layout.blocks)
    block = layout.node_block()
    Y0 = np.empty((N, ny, ny))
    Yv = np.zeros((N, ny, nb * m))
    Pj, Sv = np.eye(ny), np.zeros((ny, nb * m))
    for j in range(N):
        Sv = Phi @ Sv
        Sv[:, block[j] * m:(block[j] + 1) * m] += Gam
        Pj = Phi @ Pj
        Y0[j], Yv[j] = Pj, Sv
    C_y = wrench_jacobian(gains.model, gains.x_star) @ np.linalg.inv(gains.N)
    return HorizonPrediction(layout=layout, times=layout.node_period * np.arange(1, N + 1),
                             Phi=Phi, Gamma=Gam, Y0=Y0, Yv=Yv, C_y=C_y)


def trajectory_cost(gains: BalanceForceGains, S: np.ndarray, layout: MpcLayout, y0, V) -> float:
    """∫₀ᵀ yᵀQy + u^Δᵀ P u^Δ dt + y(T)ᵀ S y(T) with u^Δ = −K y + v, integrated exactly
    node by node (Van Loan's matrix exponential of the state and the held v): the
    ground truth the MPC's cost Σ h vᵀPv + y_0ᵀ S y_0 is checked against."""
    Acl = gains.A_y - gains.B_y @ gains.K
    ny, m = gains.B_y.shape
    K, P, Q = gains.K, gains.P, gains.Q
    # ξ = (y, v), ξ̇ = F ξ; running cost ξᵀ Wc ξ with u^Δ = [−K, I] ξ.
    F = np.zeros((ny + m, ny + m))
    F[:ny, :ny], F[:ny, ny:] = Acl, gains.B_y
    L = np.hstack([-K, np.eye(m)])
    Wc = np.zeros((ny + m, ny + m))
    Wc[:ny, :ny] = Q
    Wc += L.T @ P @ L
    # Van Loan's block exponential over sub-steps δ with ‖F‖δ ≤ 1/2: over a whole node the
    # e^{−Fᵀh} block of the fast (stiff contact) modes grows past what cancels in floats.
    h = layout.node_period
    steps = max(1, int(np.ceil(2.0 * np.linalg.norm(F, 1) * h)))
    delta = h / steps
    big = np.zeros((2 * (ny + m),) * 2)
    big[:ny + m, :ny + m] = -F.T
    big[:ny + m, ny + m:] = Wc
    big[ny + m:, ny + m:] = F
    E = sla.expm(big * delta)
    eF = E[ny + m:, ny + m:]
    Md = eF.T @ E[:ny + m, ny + m:]  # ∫₀^δ e^{Fᵀt} Wc e^{Ft} dt
    V = np.asarray(V, float).reshape(len(layout.blocks), m)
    y = np.asarray(y0, float).copy()
    J = 0.0
    for b in layout.node_block():
        xi = np.concatenate([y, V[b]])
        for _ in range(steps):
            J += xi @ Md @ xi
            xi = eF @ xi
        y = xi[:ny]
    return float(J + y @ S @ y)


def scaled_constraint_rows(lim: WrenchLimits) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """`constraint_rows` with every row in newtons: the CoP rows divided by their lever
    (t − (Y − c) f_z ≤ 0 becomes t/(Y − c) − f_z ≤ 0), the friction rows by their norm."""
    D, d, names = constraint_rows(lim)
    scale = np.ones(len(names))
    for k, name in enumerate(names):
        if name.startswith("cop_"):
            scale[k] = abs(D[k, 2])
        elif name.startswith("friction"):
            scale[k] = np.linalg.norm(D[k])
    return D / scale[:, None], d / scale, names


@dataclass
class MpcSolution:
    """The plan: v per node (N, m), V per block, slacks (N, n, 3) in N (`SLACK_KINDS`), and
    the outcome.

    status: "inactive" (v = 0 feasible: the paper's BFC, not solved), "active" (solved,
    no slack), "relaxed" (solved, some slack > `slack_tol`), "fallback" (the solver
    failed or ran out of its budget: v = 0, the paper's BFC). `active`: DAQP's working
    set at the solution (`RowGenerationLdp`; the next solve's warm start), or None.
    """

    plan: np.ndarray
    V: np.ndarray
    slack: np.ndarray
    status: str
    exitflag: int = 1
    iterations: int = 0
    solve_time: float = 0.0
    message: str = ""
    active: np.ndarray | None = None


@dataclass
class HorizonQp:
    """The constant part of the MPC's QP and its right-hand side (module docstring)."""

    prediction: HorizonPrediction
    limits: tuple[WrenchLimits, ...]
    H: np.ndarray                 # (nx, nx) over x = (V, s)
    f: np.ndarray                 # (nx,)
    A: np.ndarray                 # (rows, nx): A_V V − E s
    Dw: np.ndarray                # (rows, 6n): the rows applied to w_0
    DY: np.ndarray                # (rows, ny): the rows applied through (Y0_j − I) y_0
    d: np.ndarray                 # (rows,)
    lower: np.ndarray             # (nx,) bounds on x
    upper: np.ndarray
    n_moves: int                  # nb·m
    n_contacts: int
    slack_tol: float = 1e-6
    row_names: list = field(default_factory=list)

    @property
    def n_variables(self) -> int:
        return self.H.shape[0]

    def rhs(self, w0, y0, wrench_increments=None) -> np.ndarray:
        """b(w_0, y_0): A x ≤ b. `wrench_increments`: (N, 6n) or None, a moving reference's
        wrenches at the nodes less its wrenches now, w*(t + t_j) − w*(t): the predicted
        wrenches become w_j = w_0 + Δw*_j + C_y (y_j − y_0) (`reference_increment_rows`)."""
        b = self.d - self.Dw @ np.asarray(w0, float).reshape(-1) - self.DY @ np.asarray(y0, float)
        if wrench_increments is not None:
            b -= self.reference_increment_rows(wrench_increments)
        return b

    def reference_increment_rows(self, wrench_increments) -> np.ndarray:
        """(rows,) every node's rows applied to that node's reference increment Δw*_j."""
        N = len(self.prediction.times)
        dw = np.asarray(wrench_increments, float).reshape(N, -1)
        rows = self.A.shape[0] // N
        return np.einsum("jrk,jk->jr", self.Dw.reshape(N, rows, -1), dw).reshape(-1)

    def problem(self, w0, y0, wrench_increments=None) -> QpProblem:
        """The condensed (dense) QP at (w_0, y_0)."""
        return QpProblem(H=self.H, f=self.f, A=self.A, lower=np.full(self.A.shape[0], -np.inf),
                         upper=self.rhs(w0, y0, wrench_increments), x_lower=self.lower, x_upper=self.upper)

    def sparse_form(self, w0, y0, wrench_increments=None) -> QpProblem:
        """The same QP with the node states as variables, z = (V, s, y_1…y_N), and the
        dynamics y_j = Φ y_{j−1} + Γ v_{block(j)} as equalities (sparse matrices)."""
        pred = self.prediction
        N, ny, m = len(pred.times), pred.Phi.shape[0], pred.Gamma.shape[1]
        nV, ns = self.n_moves, self.n_variables - self.n_moves
        block = pred.layout.node_block()
        y0 = np.asarray(y0, float)
        rows_per_node = self.A.shape[0] // N
        # Dynamics: y_j − Φ y_{j−1} − Γ v_b(j) = 0 (y_0 given).
        dyn = sp.lil_matrix((N * ny, nV + ns + N * ny))
        eq = np.zeros(N * ny)
        for j in range(N):
            r = slice(j * ny, (j + 1) * ny)
            dyn[r, nV + ns + j * ny:nV + ns + (j + 1) * ny] = np.eye(ny)
            dyn[r, block[j] * m:(block[j] + 1) * m] = -pred.Gamma
            if j == 0:
                eq[r] = pred.Phi @ y0
            else:
                dyn[r, nV + ns + (j - 1) * ny:nV + ns + j * ny] = -pred.Phi
        # Wrench rows: D̂ C_y y_j − E s ≤ d̂ − D̂ w_0 + D̂ C_y y_0.
        DC = self._row_wrench_map()
        ineq = sp.lil_matrix((self.A.shape[0], nV + ns + N * ny))
        ineq[:, nV:nV + ns] = self.A[:, nV:]
        for j in range(N):
            r = slice(j * rows_per_node, (j + 1) * rows_per_node)
            ineq[r, nV + ns + j * ny:nV + ns + (j + 1) * ny] = DC
        b = self.d - self.Dw @ np.asarray(w0, float).reshape(-1) + np.tile(DC @ y0, N)
        if wrench_increments is not None:
            b -= self.reference_increment_rows(wrench_increments)
        A = sp.vstack([dyn.tocsc(), ineq.tocsc()]).tocsc()
        H = sp.block_diag([sp.csc_matrix(self.H), sp.csc_matrix((N * ny, N * ny))]).tocsc()
        f = np.concatenate([self.f, np.zeros(N * ny)])
        lower = np.concatenate([eq, np.full(self.A.shape[0], -np.inf)])
        upper = np.concatenate([eq, b])
        return QpProblem(H=H, f=f, A=A, lower=lower, upper=upper,
                         x_lower=np.concatenate([self.lower, np.full(N * ny, -np.inf)]),
                         x_upper=np.concatenate([self.upper, np.full(N * ny, np.inf)]))

    @cached_property
    def row_generation(self) -> RowGenerationLdp | None:
        """DAQP by row generation on this QP (module docstring), built on first use from the
        constant H, f, A and bounds; None if the QP lacks its structure (a row with two
        slacks)."""
        try:
            return RowGenerationLdp(self.H, self.f, self.A, self.lower, self.upper, self.n_moves)
        except ValueError:
            return None

    @property
    def n_working_set(self) -> int:
        """The size of a DAQP working set (`MpcSolution.active`), 0 without row generation."""
        rg = self.row_generation
        return 0 if rg is None else rg.n_constraints

    def light_contact_friction_offset(self, normal_forces, fraction: float) -> np.ndarray:
        """(rows,) BIG on the friction rows of a contact at a node where its reference normal
        force is below `fraction` of the mean over the QP's contacts there, else 0 (an
        `rhs_offset`: those rows dropped). The reduced model predicts a lightly loaded contact's
        tangential force poorly (the plant's contact sticks where the model's deflects), and
        its rows, binding on a measured force the plan cannot move, drove the plan to its
        bounds; the load-weighted split and the regulator keep that force small instead.
        `normal_forces`: (N, n) the reference's f_z at the nodes."""
        N = len(self.prediction.times)
        fz = np.asarray(normal_forces, float).reshape(N, self.n_contacts)
        off = np.zeros(self.A.shape[0])
        if fraction <= 0.0:
            return off
        friction_rows = self._friction_rows
        light = fz < fraction * fz.mean(axis=1, keepdims=True)
        for j, i in zip(*np.nonzero(light), strict=True):
            off[friction_rows[j, i]] = BIG
        return off

    @cached_property
    def _friction_rows(self) -> np.ndarray:
        """(N, n, facets): the row indices of each contact's friction rows at each node (the
        rows are N nodes of each contact's `scaled_constraint_rows` in turn), found once."""
        N = len(self.prediction.times)
        per_contact = [scaled_constraint_rows(lim)[2] for lim in self.limits]
        friction = [[k for k, name in enumerate(names) if name.startswith("friction")]
                    for names in per_contact]
        starts = np.concatenate([[0], np.cumsum([len(names) for names in per_contact])])
        rows_per_node = int(starts[-1])
        assert rows_per_node * N == self.A.shape[0], "the rows are N nodes of each contact's rows"
        return np.array([[j * rows_per_node + starts[i] + np.array(friction[i])
                          for i in range(self.n_contacts)] for j in range(N)])

    def _row_wrench_map(self) -> np.ndarray:
        """(rows per node, ny): the scaled constraint rows of one node applied to C_y."""
        N = len(self.prediction.times)
        rows = self.A.shape[0] // N
        return self.Dw[:rows] @ self.prediction.C_y

    def solve(self, w0, y0, solver: str = "daqp", warm_start=None, always: bool = False,
              wrench_increments=None, rhs_offset=None, warm_active=None, row_generation: bool = True,
              **settings) -> MpcSolution:
        """The plan at (w_0, y_0). "inactive" without solving when v = 0, s = 0 is feasible
        (unless `always`); `warm_start`: a previous solution's x (condensed form);
        `warm_active`: that solution's `MpcSolution.active` (DAQP by row generation);
        `wrench_increments`: a moving reference's (`rhs`); `rhs_offset`: (rows,) added to
        b (a row's bound moved, or ≥ BIG: dropped). `row_generation`: DAQP on the rows
        that matter (`RowGenerationLdp`, the default), else on all of them (the same
        optimum, slower)."""
        pred = self.prediction
        N, m = len(pred.times), pred.Gamma.shape[1]
        nb = len(pred.layout.blocks)
        b = self.rhs(w0, y0, wrench_increments)
        if rhs_offset is not None:
            b = np.minimum(b + rhs_offset, BIG)
        slack0 = np.zeros((N, self.n_contacts, len(SLACK_KINDS)))
        zero = MpcSolution(np.zeros((N, m)), np.zeros((nb, m)), slack0, "inactive")
        if not always and np.all(b >= 0.0):
            return zero
        if solver.endswith("_sparse"):
            problem = self.sparse_form(w0, y0, wrench_increments)
            if rhs_offset is not None:
                rows = self.A.shape[0]
                problem.upper[-rows:] = np.minimum(problem.upper[-rows:] + rhs_offset, BIG)
            result = solve_qp(problem, solver[:-len("_sparse")], **settings)
        elif solver == "daqp" and row_generation and self.row_generation is not None:
            warm_y = None if warm_start is None else np.asarray(warm_start, float)[:self.n_moves]
            result = self.row_generation.solve(b, warm_y, warm_active,
                                               max_iter=int(settings.get("max_iter", 10_000)))
        else:
            problem = QpProblem(H=self.H, f=self.f, A=self.A, lower=np.full(b.size, -np.inf), upper=b,
                                x_lower=self.lower, x_upper=self.upper)
            result = solve_qp(problem, solver, warm_start=warm_start, **settings)
        if not result.ok:
            zero.status, zero.exitflag, zero.message = "fallback", result.exitflag, result.message
            zero.iterations, zero.solve_time = result.iterations, result.solve_time
            return zero
        x = result.x[:self.n_variables]
        V = x[:self.n_moves].reshape(nb, m)
        s = x[self.n_moves:].reshape(N, self.n_contacts, len(SLACK_KINDS))
        return MpcSolution(plan=V[pred.layout.node_block()], V=V, slack=s,
                           status="relaxed" if s.max() > self.slack_tol else "active",
                           exitflag=result.exitflag, iterations=result.iterations,
                           solve_time=result.solve_time, active=result.active)


def build_horizon_qp(gains: BalanceForceGains, limits, layout: MpcLayout, max_correction: float = 50.0,
                     slack_linear: float = 1e3, slack_quadratic: float = 10.0) -> HorizonQp:
    """The MPC's QP around the LQR of `gains` (module docstring).

    limits: one `WrenchLimits` per contact; max_correction: |v| ≤ this (m/s², rad/s²);
    slack_linear, slack_quadratic: ρ₁ (per N) and ρ₂ (per N²) of the slacks, in the
    units of the LQR's cost (P's: (m/s²)²·s).
    """
    n = gains.model.n_contacts
    limits = tuple(limits)
    if len(limits) != n:
        raise ValueError(f"need {n} WrenchLimits, got {len(limits)}")
    if not (max_correction > 0 and slack_linear >= 0 and slack_quadratic > 0):
        raise ValueError("need max_correction > 0, slack_linear >= 0 and slack_quadratic > 0")
    pred = horizon_prediction(gains, layout)
    N, (ny, m), nb = layout.nodes, pred.Gamma.shape, len(layout.blocks)
    blocks = [scaled_constraint_rows(lim) for lim in limits]
    per = [D.shape[0] for D, _, _ in blocks]
    kinds = len(SLACK_KINDS)
    Dn = np.zeros((sum(per), 6 * n))   # one node's rows over the stacked wrenches
    En = np.zeros((sum(per), n * kinds))  # ... and over that node's slacks
    names, r = [], 0
    for i, (D, _, nm) in enumerate(blocks):
        Dn[r:r + D.shape[0], 6 * i:6 * i + 6] = D
        for k, row in enumerate(nm):
            kind = next(j for j, name in enumerate(SLACK_KINDS) if row.startswith(name))
            En[r + k, i * kinds + kind] = 1.0
        r += D.shape[0]
        names += [f"{gains.model.contacts[i].name}.{s}" for s in nm]
    dn = np.concatenate([d for _, d, _ in blocks])
    DC = Dn @ pred.C_y
    nV, ns = nb * m, N * n * kinds
    A = np.zeros((N * Dn.shape[0], nV + ns))
    DY = np.zeros((N * Dn.shape[0], ny))
    for j in range(N):
        r = slice(j * Dn.shape[0], (j + 1) * Dn.shape[0])
        A[r, :nV] = DC @ pred.Yv[j]
        A[r, nV + j * n * kinds:nV + (j + 1) * n * kinds] = -En
        DY[r] = DC @ (pred.Y0[j] - np.eye(ny))
    # Σ_k h·b_k v_kᵀ P v_k = ½ Vᵀ (2 h b_k P) V; ½ ρ₂ s² + ρ₁ s.
    H = np.zeros((nV + ns, nV + ns))
    Psym = 0.5 * (gains.P + gains.P.T)
    for k, b in enumerate(layout.blocks):
        H[k * m:(k + 1) * m, k * m:(k + 1) * m] = 2.0 * layout.node_period * b * Psym
    H[nV:, nV:] = slack_quadratic * np.eye(ns)
    f = np.concatenate([np.zeros(nV), np.full(ns, slack_linear)])
    lower = np.concatenate([np.full(nV, -max_correction), np.zeros(ns)])
    upper = np.concatenate([np.full(nV, max_correction), np.full(ns, BIG)])
    row_names = [f"t+{1000 * t:.0f}ms:{s}" for t in pred.times for s in names]
    return HorizonQp(prediction=pred, limits=limits, H=H, f=f, A=A, Dw=np.tile(Dn, (N, 1)), DY=DY,
                     d=np.tile(dn, N), lower=lower, upper=upper, n_moves=nV, n_contacts=n,
                     row_names=row_names)
