"""A tipping contact's hinge task for the whole-body QP (eq. 23).

The contact tasks of eq. (23) ask each contact's 6-D acceleration relative to the CoM
frame, u_i (eq. 7): the reduced model's viscoelastic contact holds the sole flat. A
contact that unloads (its measured normal force f_z below f_hi) with its measured centre
of pressure c = (−τ_y / f_z, τ_x / f_z) at an edge of its face is no longer a flat 6-D
contact but a hinge: the sole rolls about that edge, and the 6-D task's tangential and
rotational accelerations slide the edge it stands on. This task blends such a contact's
rows from the relative task toward

    a_P = −d · v_P                 (P: the sole's point at the measured CoP, world axes:
                                    the pivot neither slides nor lifts),
    nᵀ ω̇ = −d · nᵀ ω, tᵀ ω̇ = −d · tᵀ ω   (yaw about the sole normal n and the tilt about
                                    t = n × e damped),
    eᵀ ω̇ = −d · eᵀ ω  with weight w_e (the roll about the edge axis e: free at w_e = 0),

with e the sole's x axis at a side edge (|c_y| / h_y ≥ |c_x| / h_x), its y axis at a toe
or heel edge. The blend is continuous in the measurements,

    r = clip((f_hi − f_z) / (f_hi − f_lo), 0, 1) · clip((ρ − ρ_lo) / (ρ_hi − ρ_lo), 0, 1)
        · clip((f_z − f_0) / f_0, 0, 1),    ρ = max(|c_x| / h_x, |c_y| / h_y),

and the relative task keeps the weight (1 − r) (the last factor returns a contact whose
CoP is not measured, at a few newtons where the torque noise over f_z is centimetres, to
eq. (23)'s task).

The torque layer (eq. 2 with eq. 24) takes the contact wrenches F it assumes from its
input; on a hinge contact their tangential part is optionally limited to the friction
cone of the measured load, ‖f_t‖ ≤ μ_s f_z,measured, blended by the same r
(`friction_limited_wrenches`): the joints then do not count on a friction force the
tipping foot cannot hold.

The world accelerations are linear in the QP's q̈ through the floating-base rows of
eq. (2) (docs/modelling_notes.md §5), v̇ = E q̈ + e: a_P = J_P v̇ + J̇_P v with J_P the
translational Jacobian of P (`CalcJacobianTranslationalVelocity`) and J̇_P v its bias
acceleration, ω̇ = J_ω v̇ + J̇_ω v likewise.
"""

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

LOAD_FLOOR = 3.0  # N, f_0: the blend is 0 below f_0 and reaches its load and edge factors at 2 f_0


def joint_acceleration_map(M, tau_g, F, Cv, base, iv):
    """(E, e): v̇ = E q̈ + e, the base rows of eq. (2) solved for v̇_b (the map of
    `compiled_kernels.base_acceleration`, as a matrix). `base`, `iv`: the base's and the
    joints' v indices."""
    nv = M.shape[0]
    E = np.zeros((nv, len(iv)))
    e = np.zeros(nv)
    E[iv, np.arange(len(iv))] = 1.0
    M_bb = M[np.ix_(base, base)]
    E[base] = -np.linalg.solve(M_bb, M[np.ix_(base, iv)])
    e[base] = np.linalg.solve(M_bb, (tau_g + F - Cv)[base])
    return E, e


def hinge_blend(wrenches, limits, load_high, load_low, edge_low, edge_high):
    """(r (n,), CoP (n, 2), edge axis index (n,): 0 = the sole's x axis, 1 = its y axis) from
    the measured local wrenches (f, τ) per contact and the faces' (h_x, h_y, μ)."""
    w = np.asarray(wrenches, float).reshape(-1, 6)
    n = w.shape[0]
    r = np.zeros(n)
    cop = np.zeros((n, 2))
    axis = np.zeros(n, dtype=int)
    for k in range(n):
        fz = w[k, 2]
        if fz <= 0.0:
            continue
        hx, hy = limits[k][0], limits[k][1]
        cop[k] = (-w[k, 4] / fz, w[k, 3] / fz)
        sx, sy = abs(cop[k, 0]) / hx, abs(cop[k, 1]) / hy
        axis[k] = 0 if sy >= sx else 1
        rho = max(sx, sy)
        r_load = np.clip((load_high - fz) / (load_high - load_low), 0.0, 1.0)
        r_edge = np.clip((rho - edge_low) / (edge_high - edge_low), 0.0, 1.0)
        r[k] = r_load * r_edge * np.clip((fz - LOAD_FLOOR) / LOAD_FLOOR, 0.0, 1.0)
    return r, cop, axis


def pivot_point(cop) -> np.ndarray:
    """The sole's point at the CoP, in the contact frame (on the face, z = 0)."""
    return np.array([cop[0], cop[1], 0.0])


def pivot_rows(kin, k: int, cop, E, e):
    """(A, c, J_P): the world acceleration of the contact k's point at `cop` is A q̈ + c,
    its velocity J_P v, at the kinematics' current state."""
    p, ctx, W = kin.plant, kin.context, kin.world
    kV = JacobianWrtVariable.kV
    P = pivot_point(cop)
    J_P = p.CalcJacobianTranslationalVelocity(ctx, kV, kin.frames[k], P, W, W)
    a_P = p.CalcBiasTranslationalAcceleration(ctx, kV, kin.frames[k], P, W, W).ravel()
    return J_P @ E, J_P @ e + a_P, J_P


def angular_rows(kin, k: int, E, e):
    """(A, c, J_ω): the contact k's world angular acceleration is A q̈ + c, its angular
    velocity J_ω v."""
    p, ctx, W = kin.plant, kin.context, kin.world
    kV = JacobianWrtVariable.kV
    J = p.CalcJacobianSpatialVelocity(ctx, kV, kin.frames[k], np.zeros(3), W, W)[:3]
    alpha = p.CalcBiasSpatialAcceleration(ctx, kV, kin.frames[k], np.zeros(3), W, W).rotational()
    return J @ E, J @ e + alpha, J


def hinge_axes(R_WC, axis: int):
    """(e, n, t): the edge axis, the sole normal and t = n × e, in world."""
    edge = R_WC[:, axis]
    normal = R_WC[:, 2]
    return edge, normal, np.cross(normal, edge)


def add_hinge_tasks(H, f, kin, J_rel, bias_rel, u_des, v, blend, cops, axes, damping, roll_weight,
                    weight, E, e, iv):
    """H, f of the QP (½ξᵀHξ + fᵀξ) with each blended contact's relative task weighed
    weight·(1 − r) and its hinge task (module docstring) weight·r. Returns new arrays."""
    H = H.copy()
    f = f.copy()
    contacts = kin.contacts()
    for k, r in enumerate(blend):
        if r <= 0.0:
            continue
        A_rel = J_rel[k][:, iv]
        b_rel = u_des[6 * k:6 * k + 6] - bias_rel[k]
        H -= weight * r * (A_rel.T @ A_rel)
        f += weight * r * (A_rel.T @ b_rel)
        A_p, c_p, J_p = pivot_rows(kin, k, cops[k], E, e)
        b_p = -damping * (J_p @ v) - c_p
        H += weight * r * (A_p.T @ A_p)
        f -= weight * r * (A_p.T @ b_p)
        A_w, c_w, J_w = angular_rows(kin, k, E, e)
        w_now = J_w @ v
        edge, normal, tilt = hinge_axes(contacts[k].X_WC.rotation().matrix(), axes[k])
        for u, wt in ((normal, 1.0), (tilt, 1.0), (edge, roll_weight)):
            if wt <= 0.0:
                continue
            a = u @ A_w
            b = -damping * (u @ w_now) - u @ c_w
            H += weight * r * wt * np.outer(a, a)
            f -= weight * r * wt * b * a
    return H, f


def friction_limited_wrenches(wrenches, measured, blend, friction):
    """The local wrenches (f, τ) per contact with each blended contact's tangential force
    f_t scaled toward the cone ‖f_t‖ ≤ `friction`·f_z of its measured load:
    f_t ← f_t ((1 − r) + r·min(1, μ_s f_z,m / ‖f_t‖)). Returns a new array."""
    w = np.array(wrenches, float)
    m = np.asarray(measured, float)
    for k, r in enumerate(blend):
        if r <= 0.0:
            continue
        ft = w[6 * k:6 * k + 2]
        norm = np.linalg.norm(ft)
        cap = friction * max(m[6 * k + 2], 0.0)
        if norm > cap:
            w[6 * k:6 * k + 2] = ft * ((1.0 - r) + r * cap / norm)
    return w
