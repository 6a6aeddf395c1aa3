"""The balance-force controller's design (paper §IV.B, eqs. 15–22) and control law.

The blend weights W (eqs. 17–18), the blended system N = I − W + W M, A_y = N A N⁻¹,
B_y = N B (eqs. 20–21), the LQR gain K on (A_y, B_y, Q, P) (eq. 22) around the static
equilibrium (§IV.A), all precomputed in ``BalanceForceGains``; per tick, the blended
error y^Δ = (I − W) x^Δ + W z^Δ (eq. 16) and u = u* − K y^Δ.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from bfc_drake.bfc.equilibrium import static_equilibrium
from bfc_drake.bfc.errors import SingularBlendError
from bfc_drake.bfc.linearization import (
    blend_jacobian_analytic,
    blend_jacobian_numerical,
    linearize_analytic,
    linearize_numerical,
    model_blend_vector,
)
from bfc_drake.bfc.model import _NC, _NCOM, ReducedContact, ReducedModel, ReducedState, state_from_world
from bfc_drake.math.constants import GRAVITY_VECTOR
from bfc_drake.math.lqr import LqrError, continuous_lqr, paper_block_weights

__all__ = [
    "BalanceForceGains", "blend_weights", "blended_system", "design_balance_force_controller",
    "blended_error", "control", "with_free_contacts",
]


def blend_weights(n_contacts: int, w_f=(0.0, 0.0, 0.5), w_t=(0.5, 0.5, 0.0)) -> np.ndarray:
    """Diagonal of W (eqs. 17–18): zeros on the CoM block, (w_f, w_t, 0, 0) per contact.

    w_f, w_t may be one 3-vector for all contacts or an (n, 3) array.
    """
    wf = np.broadcast_to(np.asarray(w_f, float), (n_contacts, 3))
    wt = np.broadcast_to(np.asarray(w_t, float), (n_contacts, 3))
    blk = np.concatenate([wf, wt, np.zeros((n_contacts, 6))], axis=1)
    return np.concatenate([np.zeros(_NCOM), blk.reshape(-1)])


def blended_system(A: np.ndarray, B: np.ndarray, M: np.ndarray, w_diag: np.ndarray,
                   cond_max: float = 1e12):
    """N = I − W + W M (eq. 20), A_y = N A N⁻¹, B_y = N B (eq. 21).

    ``w_diag`` is the full diagonal of W (any entries allowed, for experiments).
    Raises SingularBlendError when cond(N) > cond_max.
    """
    w = np.asarray(w_diag, float)
    n = A.shape[0]
    if w.shape != (n,):
        raise ValueError(f"w_diag must have length {n}, got {w.shape}")
    N = np.eye(n) - np.diag(w) + w[:, None] * M
    cond = np.linalg.cond(N)
    if not np.isfinite(cond) or cond > cond_max:
        bad = np.nonzero(np.all(np.abs(N) < 1e-12, axis=1))[0]
        hint = (f"; rows {bad.tolist()} of N are zero (weight 1 on a component whose M-row is zero)"
                if bad.size else "")
        raise SingularBlendError(f"N = I − W + W M is singular (cond = {cond:.3g} > {cond_max:.0e})"
                                 f"{hint}; choose W so that N is invertible (eq. 20)")
    Ninv = np.linalg.inv(N)
    return N, N @ A @ Ninv, N @ B


# --------------------------------------------------------------------------- controller

def _weights(n: int, Q_com, Q_c, P) -> tuple[np.ndarray, np.ndarray]:
    """Q = diag(Q_com, Q_c, …) from 4-lists (paper order) or 12×12 blocks; P scalar/6-list/full."""
    if np.ndim(Q_com) == 1 and np.ndim(Q_c) == 1:
        Q, _ = paper_block_weights(n, Q_com, Q_c)
    elif np.ndim(Q_com) == 2 and np.ndim(Q_c) == 2:
        Q = np.zeros((_NCOM + _NC * n,) * 2)
        for k, blk in enumerate([np.asarray(Q_com, float)] + [np.asarray(Q_c, float)] * n):
            Q[12 * k:12 * k + 12, 12 * k:12 * k + 12] = blk
    else:
        raise LqrError("give Q_com and Q_c both as 4-lists or both as 12x12 matrices")
    if np.ndim(P) == 2:
        Pm = np.asarray(P, float)
    else:
        Pm = np.diag(np.tile(np.broadcast_to(np.asarray(P, float), (6,)), n))
    return Q, Pm


@dataclass
class BalanceForceGains:
    """Everything the controller needs, precomputed (§IV.B)."""

    model: ReducedModel
    x_star: ReducedState
    z_star: np.ndarray
    u_star: np.ndarray
    A: np.ndarray
    B: np.ndarray
    M: np.ndarray
    W: np.ndarray            # diagonal of W
    N: np.ndarray
    A_y: np.ndarray
    B_y: np.ndarray
    Q: np.ndarray
    P: np.ndarray
    K: np.ndarray
    wrenches_local: np.ndarray
    wrenches_world: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    build_time_s: dict
    # precomputed for blended_error(): the z slots of the state, z* and R*ᵀ
    z_index: np.ndarray = field(repr=False, default=None)
    zf_star: np.ndarray = field(repr=False, default=None)
    zt_star: np.ndarray = field(repr=False, default=None)
    RT_star: np.ndarray = field(repr=False, default=None)
    RcbT_star: np.ndarray = field(repr=False, default=None)

    def design_values(self) -> dict:
        """Every field but the wall times: what a design computed from it depends on (the
        design cache's key, `bfc_drake.design_cache`)."""
        return {k: v for k, v in vars(self).items() if k != "build_time_s"}


def design_balance_force_controller(mass: float, inertia, com_position, base_rotation,
                                    contacts: Sequence[ReducedContact],
                                    Q_com=(1e4, 1.0, 3e4, 1.0), Q_c=(3e4, 1.0, 3e4, 1.0),
                                    P=1.0, w_f=(0.0, 0.0, 0.5), w_t=(0.5, 0.5, 0.0),
                                    desired_wrenches=None, wrench_weights=None,
                                    gravity=GRAVITY_VECTOR, analytic: bool = True) -> BalanceForceGains:
    """Build the balance-force controller (eqs. 14–22) around the static equilibrium.

    Q_com, Q_c: the paper's 4-block lists (position, orientation, linear velocity,
    angular velocity) — see ``paper_block_weights`` — or full matrices; P: scalar,
    6-vector, or a full (6n × 6n) matrix. Raises SingularBlendError, LqrError
    subclasses, InfeasibleWrenchError or EquilibriumError.
    """
    t0 = time.perf_counter()
    eq = static_equilibrium(mass, inertia, com_position, base_rotation, contacts,
                            desired_wrenches, wrench_weights, gravity)
    model, xs = eq.model, eq.x_star
    n = model.n_contacts
    t1 = time.perf_counter()
    if analytic:
        A, B = linearize_analytic(model, xs)
        M = blend_jacobian_analytic(model, xs)
    else:
        A, B = linearize_numerical(model, xs)
        M = blend_jacobian_numerical(model, xs)
    w = blend_weights(n, w_f, w_t)
    N, Ay, By = blended_system(A, B, M, w)
    t2 = time.perf_counter()
    Qm, Pm = _weights(n, Q_com, Q_c, P)
    K, _ = continuous_lqr(Ay, By, Qm, Pm)
    t3 = time.perf_counter()
    z_star = model_blend_vector(model, xs)
    zblk = z_star[_NCOM:].reshape(n, _NC)
    zidx = np.concatenate([np.arange(_NCOM + _NC * i, _NCOM + _NC * i + 6) for i in range(n)])
    gains = BalanceForceGains(
        model=model, x_star=xs, z_star=z_star, u_star=eq.u_star, A=A, B=B, M=M, W=w, N=N,
        A_y=Ay, B_y=By, Q=Qm, P=Pm, K=K, wrenches_local=eq.wrenches_local,
        wrenches_world=eq.wrenches_world,
        closed_loop_eigenvalues=np.linalg.eigvals(Ay - By @ K),
        build_time_s=dict(equilibrium=t1 - t0, linearization=t2 - t1, lqr=t3 - t2,
                          total=time.perf_counter() - t0),
        z_index=zidx, zf_star=zblk[:, 0:3].copy(), zt_star=zblk[:, 3:6].copy(),
        RT_star=xs.R.T.copy(), RcbT_star=np.swapaxes(xs.R_cb, 1, 2).copy())
    return gains


def blended_error(gains: BalanceForceGains, x: ReducedState, measured_wrenches) -> np.ndarray:
    """y^Δ = (I − W) x^Δ + W z^Δ (eq. 16), z^Δ = z − z* from the F/T readings (eq. 15).

    ``measured_wrenches``: (n, 6) contact-frame wrenches on the robot (F/T readings).
    """
    g = gains
    xs = g.x_star
    mdl = g.model
    n = xs.p_c.shape[0]
    xd = np.empty(_NCOM + _NC * n)
    xd[0:3] = x.p_com - xs.p_com
    xd[3:6] = x.v_com - xs.v_com
    Mr = x.R @ g.RT_star
    xd[6:9] = (0.5 * (Mr[2, 1] - Mr[1, 2]), 0.5 * (Mr[0, 2] - Mr[2, 0]), 0.5 * (Mr[1, 0] - Mr[0, 1]))
    xd[9:12] = x.omega - xs.omega
    blk = xd[_NCOM:].reshape(n, _NC)
    blk[:, 0:3] = x.p_c - xs.p_c
    Mc = x.R_cb @ g.RcbT_star
    blk[:, 3] = 0.5 * (Mc[:, 2, 1] - Mc[:, 1, 2])
    blk[:, 4] = 0.5 * (Mc[:, 0, 2] - Mc[:, 2, 0])
    blk[:, 5] = 0.5 * (Mc[:, 1, 0] - Mc[:, 0, 1])
    blk[:, 6:9] = x.v_c - xs.v_c
    blk[:, 9:12] = x.omega_cb - xs.omega_cb
    w = np.asarray(measured_wrenches, float).reshape(n, 6)
    zd = np.empty((n, 6))
    zd[:, 0:3] = -(x.R_cb @ (mdl.K_fp_inv @ w[:, :3, None]))[..., 0] - g.zf_star
    zd[:, 3:6] = -(x.R_cb @ (mdl.K_tp_inv @ w[:, 3:, None]))[..., 0] - g.zt_star
    y = (1.0 - g.W) * xd
    y[g.z_index] += g.W[g.z_index] * zd.reshape(-1)
    return y


def control(gains: BalanceForceGains, x: ReducedState, measured_wrenches) -> np.ndarray:
    """u = u* − K y^Δ (eq. 22), with y^Δ from `blended_error` (eq. 16)."""
    return gains.u_star - gains.K @ blended_error(gains, x, measured_wrenches)


def with_free_contacts(gains: BalanceForceGains, contacts: Sequence[ReducedContact],
                       free: dict[int, float], Q_com=(1e4, 1.0, 3e4, 1.0), Q_c=(3e4, 1.0, 3e4, 1.0), P=1.0,
                       w_f=(0.0, 0.0, 0.5), w_t=(0.5, 0.5, 0.0)) -> BalanceForceGains:
    """The design `gains` of the loaded contacts, in the layout of all `contacts`.

    `free`: {index in `contacts`: height (m)}, contacts that start free (a motion adds them
    later), each posed `height` above its site along its normal: its rest pose, the site,
    is its pose moved down by that height. The loaded contacts keep their blocks of x*,
    z*, K (and A, B, M, N, A_y, B_y); a free contact's rows and columns of K are zero, its
    wrench and z* zero; Q, P and W are the full ones (eqs. 17–18, 22), for the designs of
    the contact set's changes (`bfc.motion.transition_gains`)."""
    n = len(contacts)
    loaded = [i for i in range(n) if i not in free]
    if len(loaded) != gains.model.n_contacts or not loaded:
        raise ValueError(f"{len(loaded)} loaded contacts for a design of {gains.model.n_contacts}")
    sub = gains.model
    rest_p = np.empty((n, 3))
    rest_R = np.empty((n, 3, 3))
    rest_p[loaded] = sub.rest_positions
    rest_R[loaded] = sub.rest_rotations
    for i, h in free.items():
        rest_p[i] = contacts[i].position - h * contacts[i].rotation[:, 2]
        rest_R[i] = contacts[i].rotation
    model = ReducedModel(sub.mass, sub.inertia, contacts, rest_p, rest_R, sub.gravity)
    xs0 = gains.x_star
    xs = state_from_world(xs0.p_com, np.zeros(3), xs0.R, np.zeros(3),
                          np.stack([c.position for c in contacts]), np.stack([c.rotation for c in contacts]))
    blocks = [np.arange(_NCOM + _NC * i, _NCOM + _NC * (i + 1)) for i in loaded]
    cols = np.concatenate([np.arange(_NCOM)] + blocks)
    rows = np.concatenate([np.arange(6 * i, 6 * i + 6) for i in loaded])
    ny, nu = _NCOM + _NC * n, 6 * n

    def embed(X, r, c, shape):
        out = np.zeros(shape)
        out[np.ix_(r, c)] = X
        return out

    w = blend_weights(n, w_f, w_t)
    Qm, Pm = _weights(n, Q_com, Q_c, P)
    z_star = np.zeros(ny)
    z_star[cols] = gains.z_star
    zblk = z_star[_NCOM:].reshape(n, _NC)
    wl = np.zeros((n, 6))
    wl[loaded] = gains.wrenches_local
    ww = np.zeros((n, 6))
    ww[loaded] = gains.wrenches_world
    zidx = np.concatenate([np.arange(_NCOM + _NC * i, _NCOM + _NC * i + 6) for i in range(n)])
    N = embed(gains.N, cols, cols, (ny, ny))
    N[np.diag_indices(ny)] = np.where(N.diagonal() == 0.0, 1.0, N.diagonal())
    return BalanceForceGains(
        model=model, x_star=xs, z_star=z_star, u_star=np.zeros(nu),
        A=embed(gains.A, cols, cols, (ny, ny)), B=embed(gains.B, cols, rows, (ny, nu)),
        M=embed(gains.M, cols, cols, (ny, ny)), W=w, N=N, A_y=embed(gains.A_y, cols, cols, (ny, ny)),
        B_y=embed(gains.B_y, cols, rows, (ny, nu)), Q=Qm, P=Pm, K=embed(gains.K, rows, cols, (nu, ny)),
        wrenches_local=wl, wrenches_world=ww, closed_loop_eigenvalues=gains.closed_loop_eigenvalues,
        build_time_s=gains.build_time_s, z_index=zidx, zf_star=zblk[:, 0:3].copy(),
        zt_star=zblk[:, 3:6].copy(), RT_star=xs.R.T.copy(), RcbT_star=np.swapaxes(xs.R_cb, 1, 2).copy())
