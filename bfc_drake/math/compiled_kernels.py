"""The controllers' per-tick arithmetic, compiled.

Each kernel is one formula of the paper's blocks on small arrays, the same
arithmetic as the numpy it replaces (`tests/test_compiled_kernels.py` checks each
against a numpy reference to round-off). Inside the closed loop nothing is in the
CPU's caches and every numpy call costs 3–10 µs of interpreter and dispatch; a
kernel is one call. They are compiled by numba on first use and cached on disk
(`cache=True`: `__pycache__`), so a new process loads them in milliseconds.

Some kernels put a tick's consecutive calls into one (`contact_and_com_states`,
`passivity_actuation`, `reference_velocity_update`, `whole_body_qp_step`, ...): inside
the loop each call from Python costs a few microseconds of dispatch and of boxing its
results, more than the arithmetic of most. They call the kernels they stand for, so
their arithmetic, every BLAS call included, and the layouts of their results are those
of the separate calls, bit for bit (`tests/test_tick_kernels.py`).

Nothing here knows about Drake: the callers pass arrays.
"""

import numpy as np
from numba import njit


@njit(cache=True)
def _cross(a, b):
    """`so3.cross` compiled (a kernel can call only compiled functions): the same arithmetic."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def _rt(R, a):
    """Rᵀ a for a 3 × 3 R and a 3-vector a."""
    return np.array([R[0, 0] * a[0] + R[1, 0] * a[1] + R[2, 0] * a[2],
                     R[0, 1] * a[0] + R[1, 1] * a[1] + R[2, 1] * a[2],
                     R[0, 2] * a[0] + R[1, 2] * a[1] + R[2, 2] * a[2]])


@njit(cache=True)
def relative_contact_kinematics(X, v, J_W, A, J_B, alpha_B, R, w, p_com, v_com, J_com, a_com):
    """Each contact's pose, velocity, Jacobian and bias in the CoM frame
    (`kinematics` module docstring; the reduced model's x, eq. 6, and u, eq. 7).

    X: (n, 3, 4) contact poses [R_WC | p_WC]; v: the generalized velocities; J_W:
    (n, 6, nv) the contacts' spatial velocity Jacobians (ω, v rows: V = J_W v); A: (n, 6)
    their bias accelerations (α, a); J_B, alpha_B: the base's angular velocity Jacobian
    (3, nv) and bias angular acceleration; R, w: the base's orientation and angular velocity; p_com, v_com,
    J_com, a_com: the CoM's; all in world.

    Returns p_rel (n, 3), R_rel (n, 3, 3), v_rel (n, 3), w_rel (n, 3), J_rel (n, 6, nv),
    bias (n, 6) and the stacked contact states (n·18: p_rel, R_rel row-major, v_rel, ω_rel).
    """
    n = X.shape[0]
    nv = J_W.shape[2]
    p_rel = np.empty((n, 3))
    R_rel = np.empty((n, 3, 3))
    v_rel = np.empty((n, 3))
    w_rel = np.empty((n, 3))
    J_rel = np.empty((n, 6, nv))
    bias = np.empty((n, 6))
    flat = np.empty(18 * n)
    for k in range(n):
        V = J_W[k] @ v
        r = X[k, :, 3] - p_com
        rdot = V[3:] - v_com
        dw = V[:3] - w
        w_x_r = _cross(w, r)
        p_rel[k] = _rt(R, r)
        v_rel[k] = _rt(R, rdot - w_x_r)
        w_rel[k] = _rt(R, dw)
        for i in range(3):
            for j in range(3):
                R_rel[k, i, j] = R[0, i] * X[k, 0, j] + R[1, i] * X[k, 1, j] + R[2, i] * X[k, 2, j]
        # Jacobian rows, world: (J_v,c − J_v,com + S(r) J_ω) and (J_ω,c − J_ω); then Rᵀ.
        lin = np.empty((3, nv))
        ang = np.empty((3, nv))
        for c in range(nv):
            jw0, jw1, jw2 = J_B[0, c], J_B[1, c], J_B[2, c]
            lin[0, c] = J_W[k, 3, c] - J_com[0, c] + r[1] * jw2 - r[2] * jw1
            lin[1, c] = J_W[k, 4, c] - J_com[1, c] + r[2] * jw0 - r[0] * jw2
            lin[2, c] = J_W[k, 5, c] - J_com[2, c] + r[0] * jw1 - r[1] * jw0
            ang[0, c] = J_W[k, 0, c] - jw0
            ang[1, c] = J_W[k, 1, c] - jw1
            ang[2, c] = J_W[k, 2, c] - jw2
        for i in range(3):
            for c in range(nv):
                J_rel[k, i, c] = R[0, i] * lin[0, c] + R[1, i] * lin[1, c] + R[2, i] * lin[2, c]
                J_rel[k, 3 + i, c] = R[0, i] * ang[0, c] + R[1, i] * ang[1, c] + R[2, i] * ang[2, c]
        b_lin = (A[k, 3:] - a_com - _cross(alpha_B, r) - 2.0 * _cross(w, rdot) + _cross(w, w_x_r))
        b_ang = A[k, :3] - alpha_B - _cross(w, dw)
        bias[k, :3] = _rt(R, b_lin)
        bias[k, 3:] = _rt(R, b_ang)
        s = 18 * k
        flat[s:s + 3] = p_rel[k]
        for i in range(3):
            for j in range(3):
                flat[s + 3 + 3 * i + j] = R_rel[k, i, j]
        flat[s + 12:s + 15] = v_rel[k]
        flat[s + 15:s + 18] = w_rel[k]
    return p_rel, R_rel, v_rel, w_rel, J_rel, bias, flat


@njit(cache=True)
def generalized_contact_forces(J_W, X, wrenches):
    """F of eq. (3): Σ_k J_W,kᵀ (R_k τ_k, R_k f_k), for contact-frame wrenches (f, τ)
    (n·6), J_W (n, 6, nv) angular rows first and X (n, 3, 4) the contact poses."""
    n = J_W.shape[0]
    nv = J_W.shape[2]
    F = np.zeros(nv)
    G = np.empty(6)
    for k in range(n):
        w = wrenches[6 * k:6 * k + 6]
        for i in range(3):
            G[i] = X[k, i, 0] * w[3] + X[k, i, 1] * w[4] + X[k, i, 2] * w[5]
            G[3 + i] = X[k, i, 0] * w[0] + X[k, i, 1] * w[1] + X[k, i, 2] * w[2]
        for c in range(nv):
            acc = 0.0
            for i in range(6):
                acc += J_W[k, i, c] * G[i]
            F[c] += acc
    return F


@njit(cache=True)
def passivity_torques(M, Cv, tau_g, F, Mdot, v, a_dot_r, e, lam, B):
    """Eq. (2) with the torque layer's feedback (eq. 24), before saturation:

        Bᵀ (M α̇_r + C v − τ_g − F + C e + λ M e),    e = α_r − v,

    where C e = ½Ṁe + (r (v·e) − v (r·e))/‖v‖², r = C v − ½Ṁv, is the product with
    `RobotKinematics.coriolis_matrix`'s C (Ṁ − 2C skew, C v = the bias) without forming C.
    """
    nv = M.shape[0]
    Me = M @ e
    Ce = 0.5 * (Mdot @ e)
    vv = 0.0
    for i in range(nv):
        vv += v[i] * v[i]
    if vv > 1e-12:
        r = Cv - 0.5 * (Mdot @ v)
        ve = 0.0
        re = 0.0
        for i in range(nv):
            ve += v[i] * e[i]
            re += r[i] * e[i]
        Ce += (r * ve - v * re) / vv
    tau = M @ a_dot_r + Cv - tau_g - F + Ce + lam * Me
    return B.T @ tau


@njit(cache=True)
def saturate(u, u_max):
    """(clip(u, −u_max, u_max), whether u was finite); a non-finite u gives zeros."""
    out = np.empty_like(u)
    for i in range(u.shape[0]):
        if not np.isfinite(u[i]):
            return np.zeros_like(u), False
        out[i] = min(max(u[i], -u_max[i]), u_max[i])
    return out, True


@njit(cache=True)
def _vee_of_skew_part(M):
    """½ (M − Mᵀ)^∨: the small-angle rotation vector of a rotation M near identity
    (`so3.axis_sine` compiled, the same arithmetic)."""
    return np.array([0.5 * (M[2, 1] - M[1, 2]), 0.5 * (M[0, 2] - M[2, 0]), 0.5 * (M[1, 0] - M[0, 1])])


@njit(cache=True)
def blended_error(com_state, contact_states, wrenches, p_com_s, v_com_s, RT_s, omega_s, p_c_s, RcbT_s,
                  v_c_s, omega_cb_s, K_fp_inv, K_tp_inv, zf_s, zt_s, W, z_index):
    """y^Δ = (I − W) x^Δ + W z^Δ (eq. 16), with z^Δ = z − z* from the F/T readings
    (eq. 15), as `bfc_drake.bfc.design.blended_error`, from the estimator's flat vectors.

    com_state: (p_com, v_com, R row-major, ω); contact_states: per contact (p_c, R_cb
    row-major, v_c, ω_cb); wrenches: per contact (f, τ) in the contact frame. The `_s`
    arguments are x*'s fields (RT_s = R*ᵀ, RcbT_s = R_cb*ᵀ), z*'s force and torque
    slots and the blend's diagonal W with the z slots of the state (z_index).
    """
    n = p_c_s.shape[0]
    xd = np.empty(12 + 12 * n)
    zd = np.empty(6 * n)
    R = com_state[6:15].reshape(3, 3)
    xd[0:3] = com_state[0:3] - p_com_s
    xd[3:6] = com_state[3:6] - v_com_s
    xd[6:9] = _vee_of_skew_part(R @ RT_s)
    xd[9:12] = com_state[15:18] - omega_s
    for k in range(n):
        s = contact_states[18 * k:18 * k + 18]
        R_cb = s[3:12].reshape(3, 3)
        o = 12 + 12 * k
        xd[o:o + 3] = s[0:3] - p_c_s[k]
        xd[o + 3:o + 6] = _vee_of_skew_part(R_cb @ RcbT_s[k])
        xd[o + 6:o + 9] = s[12:15] - v_c_s[k]
        xd[o + 9:o + 12] = s[15:18] - omega_cb_s[k]
        zd[6 * k:6 * k + 3] = -(R_cb @ (K_fp_inv[k] @ wrenches[6 * k:6 * k + 3])) - zf_s[k]
        zd[6 * k + 3:6 * k + 6] = -(R_cb @ (K_tp_inv[k] @ wrenches[6 * k + 3:6 * k + 6])) - zt_s[k]
    y = (1.0 - W) * xd
    for i in range(z_index.shape[0]):
        y[z_index[i]] += W[z_index[i]] * zd[i]
    return y


@njit(cache=True)
def whole_body_qp_terms(J_rel, bias, u_des, q, v, iq, iv, q_ref, kp, kd, W_contact, W_posture, reg):
    """H and f of eq. (23)'s ½ξᵀHξ + fᵀξ over the joint accelerations ξ = q̈:
    ‖W (A ξ − b)‖² + reg ‖ξ‖², with one 6-row task per contact, J_rel's joint columns
    ξ = u − J̇_rel v, and the posture rows ξ = k_p (q_ref − q) − k_d q̇.
    """
    n = J_rel.shape[0]
    nj = iv.shape[0]
    A = np.empty((6 * n, nj))
    b = np.empty(6 * n)
    for k in range(n):
        for i in range(6):
            b[6 * k + i] = u_des[6 * k + i] - bias[k, i]
            for j in range(nj):
                A[6 * k + i, j] = J_rel[k, i, iv[j]]
    H = W_contact * (A.T @ A)
    f = -W_contact * (A.T @ b)
    for j in range(nj):
        H[j, j] += W_posture + reg
        f[j] -= W_posture * (kp * (q_ref[j] - q[iq[j]]) - kd * v[iv[j]])
    return H, f


@njit(cache=True)
def base_acceleration(M, tau_g, F, Cv, qdd, base, iv):
    """v̇ with the joints' q̈ and the base's from eq. (2)'s unactuated rows:
    M_bb v̇_b = (τ_g + Jᵀ F − C v)_b − M_bj q̈."""
    nv = M.shape[0]
    nb = base.shape[0]
    vdot = np.zeros(nv)
    for j in range(iv.shape[0]):
        vdot[iv[j]] = qdd[j]
    M_bb = np.empty((nb, nb))
    rhs = np.empty(nb)
    for i in range(nb):
        bi = base[i]
        acc = tau_g[bi] + F[bi] - Cv[bi]
        for j in range(iv.shape[0]):
            acc -= M[bi, iv[j]] * qdd[j]
        rhs[i] = acc
        for j in range(nb):
            M_bb[i, j] = M[bi, base[j]]
    vb = np.linalg.solve(M_bb, rhs)
    for i in range(nb):
        vdot[base[i]] = vb[i]
    return vdot


@njit(cache=True)
def sensor_wrenches(reactions, X, mg_W, p_CScm):
    """The F/T readings' statics: per contact the wrench (f, τ) of the environment on
    the sensor's child at the contact frame, in that frame, from the weld's reaction
    (τ, f) on the child (`reactions`, (n, 6), in the weld frame = the contact frame),
    the child's weight m g (world) at its CoM p_CScm (contact frame), and the contact
    poses X (n, 3, 4): F_contact + F_weld + weight = 0.
    """
    n = reactions.shape[0]
    out = np.empty(6 * n)
    for k in range(n):
        R = X[k, :, :3]
        mg_C = _rt(R, mg_W[k])
        arm = _cross(p_CScm[k], mg_C)
        for i in range(3):
            out[6 * k + i] = -reactions[k, 3 + i] - mg_C[i]
            out[6 * k + 3 + i] = -reactions[k, i] - arm[i]
    return out


@njit(cache=True)
def all_finite(a):
    """No NaN or infinity in `a` (np.isfinite(a).all(), without its temporary)."""
    for x in a.flat:
        if not np.isfinite(x):
            return False
    return True


@njit(cache=True)
def interior_box_qp(H, f, bound):
    """The minimizer of ½xᵀHx + fᵀx when it lies within |x| ≤ bound: (x, True); else
    (x, False) and the box QP needs an active-set solve. H must be symmetric positive
    definite: it is solved by its Cholesky factor (a non-positive pivot gives False)."""
    n = H.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = H[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return np.zeros(n), False
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            acc = H[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / L[j, j]
    x = np.empty(n)
    for i in range(n):  # L y = −f
        acc = -f[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = y
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n):
        if not (abs(x[i]) <= bound[i]):
            return x, False
    return x, True


@njit(cache=True)
def integrate_reference_velocity(alpha_r, alpha_r_dot, period, leak, v, base_start, base_stop):
    """α_r ← α_r + T α̇_r (eq. 24's reference), leaking toward α at `leak` (1/s) when
    leak > 0, and with the unactuated base's part reset to the measured α."""
    out = alpha_r + period * alpha_r_dot
    if leak > 0.0:
        out -= (1.0 - np.exp(-leak * period)) * (out - v)
    for i in range(base_start, base_stop):
        out[i] = v[i]
    return out


@njit(cache=True)
def contact_and_com_states(X, v, J_W, A, J_B, alpha_B, R, w, p_com, v_com, J_com, a_com):
    """`relative_contact_kinematics`' J_rel, bias and stacked contact states, and the
    estimator's CoM state (p_com, v_com, R row-major, ω): what a tick reads, in one
    call (its p_rel, R_rel, v_rel and ω_rel are slices of the contact states)."""
    _, _, _, _, J_rel, bias, flat = relative_contact_kinematics(X, v, J_W, A, J_B, alpha_B, R, w, p_com,
                                                                v_com, J_com, a_com)
    com_state = np.empty(18)
    com_state[0:3] = p_com
    com_state[3:6] = v_com
    for i in range(3):
        for j in range(3):
            com_state[6 + 3 * i + j] = R[i, j]
    com_state[15:18] = w
    return J_rel, bias, flat, com_state


@njit(cache=True)
def passivity_actuation(M, Cv, tau_g, F, Mdot, v, a_dot_r, alpha_r, lam, B, u_max):
    """The torque layer's actuation: `saturate(passivity_torques(..., α_r − v, ...), u_max)`,
    one call a tick; returns (u, whether τ was finite)."""
    return saturate(passivity_torques(M, Cv, tau_g, F, Mdot, v, a_dot_r, alpha_r - v, lam, B), u_max)


@njit(cache=True)
def reference_velocity_update(alpha_r, alpha_r_dot, period, leak, v, base_start, base_stop):
    """α_r's update: `integrate_reference_velocity` when α̇_r is finite, else α_r ← α
    (a copy of v)."""
    if all_finite(alpha_r_dot):
        return integrate_reference_velocity(alpha_r, alpha_r_dot, period, leak, v, base_start, base_stop)
    return v.copy()


@njit(cache=True)
def difference(a, b):
    """a − b (the torque layer's α_r − α), one call."""
    return a - b


@njit(cache=True)
def whole_body_qp_step(J_rel, bias, u_des, q, v, iq, iv, q_ref, kp, kd, W_contact, W_posture, reg, bound,
                       M, tau_g, F, Cv, base):
    """The QP's common tick in one call: `whole_body_qp_terms`, and when H and f are finite
    and `interior_box_qp`'s minimizer lies in the box and is finite, the base acceleration
    of that q̈ (`base_acceleration`). Returns (v̇, True) then; else (an empty array, False),
    and the caller takes the general path (the active-set solve or the fallbacks)."""
    H, f = whole_body_qp_terms(J_rel, bias, u_des, q, v, iq, iv, q_ref, kp, kd, W_contact, W_posture, reg)
    if not (all_finite(H) and all_finite(f)):
        return np.empty(0), False
    qdd, inside = interior_box_qp(H, f, bound)
    if not (inside and all_finite(qdd)):
        return np.empty(0), False
    return base_acceleration(M, tau_g, F, Cv, qdd, base, iv), True


@njit(cache=True, error_model="numpy")
def base_rotation_and_rate(x, iq, iw):
    """(R_WB, ω_WB) of a floating base from the state x: the rotation of the quaternion
    x[iq:iq + 4] = (w, x, y, z), scaled by 2/‖q‖² as Drake's RotationMatrix of a
    quaternion, and a copy of x[iw:iw + 3]. (numpy's error model: a zero quaternion
    divides to inf, as numpy's scalars do, rather than raising.)"""
    w, a, b, c = x[iq], x[iq + 1], x[iq + 2], x[iq + 3]
    s = 2.0 / (w * w + a * a + b * b + c * c)
    sa, sb, sc = s * a, s * b, s * c
    wa, wb, wc = w * sa, w * sb, w * sc
    aa, ab, ac, bb, bc, cc = a * sa, a * sb, a * sc, b * sb, b * sc, c * sc
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1.0 - bb - cc, ab - wc, ac + wb
    R[1, 0], R[1, 1], R[1, 2] = ab + wc, 1.0 - aa - cc, bc - wa
    R[2, 0], R[2, 1], R[2, 2] = ac - wb, bc + wa, 1.0 - aa - bb
    return R, x[iw:iw + 3].copy()


@njit(cache=True)
def base_rows_over_mass(M, Cv, start, mass):
    """(M[start:start + 3] / m, Cv[start:start + 3] / m): the CoM's Jacobian (column-major,
    as numpy leaves the rows of Drake's M) and bias acceleration from the floating base's
    translational rows (`RobotKinematics.com_jacobian_bias`)."""
    nv = M.shape[1]
    J_t = np.empty((nv, 3))
    a = np.empty(3)
    for i in range(3):
        for j in range(nv):
            J_t[j, i] = M[start + i, j] / mass
        a[i] = Cv[start + i] / mass
    return J_t.T, a


@njit(cache=True)
def perturbed_positions(q, qd, eps):
    """(q + ε q̇, q − ε q̇): the positions of Ṁ's central difference, in one call."""
    plus = np.empty_like(q)
    minus = np.empty_like(q)
    for i in range(q.shape[0]):
        step = eps * qd[i]
        plus[i] = q[i] + step
        minus[i] = q[i] - step
    return plus, minus


@njit(cache=True)
def central_difference(A_plus, A_minus, eps):
    """(A₊ − A₋) / (2ε), column-major as numpy leaves the difference of Drake's matrices."""
    n, m = A_plus.shape
    out = np.empty((m, n)).T
    h = 2.0 * eps
    for j in range(m):
        for i in range(n):
            out[i, j] = (A_plus[i, j] - A_minus[i, j]) / h
    return out


@njit(cache=True)
def finite_inputs(x, u, w):
    """(x and u are finite, w is finite): the QP's input checks in one call."""
    return all_finite(x) and all_finite(u), all_finite(w)


@njit(cache=True)
def add_row(a, block, row):
    """a + block[row] (the F/T readings: the true wrenches and one tick's noise)."""
    return a + block[row]


def warm_up(nv: int = 32, nu: int = 26, n: int = 2) -> None:
    """Load (or compile) every kernel for the argument types of the closed loop.

    Numba compiles one specialization per argument layout, on first call. These calls
    use the loop's own layouts: Drake returns matrices column-major (M, Ṁ, J_com, B)
    and discrete states read-only, and `np.array` stacks row-major. `build_diagram`
    calls this, so that the loading (~0.3 s; ~11 s to compile them all on a fresh
    checkout) is part of the build and not of the first tick;
    `tests/test_compiled_kernels.py` checks that a closed loop then adds no
    specialization.
    """
    def col(shape):
        return np.asfortranarray(np.eye(*shape))

    z1 = np.zeros(nv)
    idx = np.arange(6, nv, dtype=np.int64)
    X = np.zeros((n, 3, 4))
    X[:, :, :3] = np.eye(3)
    J_W = np.zeros((n, 6, nv))
    relative_contact_kinematics(X, z1, J_W, np.zeros((n, 6)), np.zeros((3, nv)), np.zeros(3), np.eye(3),
                                np.zeros(3), np.zeros(3), np.zeros(3), col((3, nv)), np.zeros(3))
    generalized_contact_forces(J_W, X, np.zeros(6 * n))
    M = col((nv, nv))
    passivity_torques(M, z1, z1, z1, col((nv, nv)), z1, z1, z1, 1.0, col((nv, nu)))
    saturate(np.zeros(nu), np.ones(nu))
    eye3 = np.zeros((n, 3, 3)) + np.eye(3)
    blended_error(np.zeros(18), np.zeros(18 * n), np.zeros(6 * n), np.zeros(3), np.zeros(3), np.eye(3),
                  np.zeros(3), np.zeros((n, 3)), eye3, np.zeros((n, 3)), np.zeros((n, 3)), eye3, eye3,
                  np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(12 + 12 * n), np.arange(6, dtype=np.int64))
    H, f = whole_body_qp_terms(J_W, np.zeros((n, 6)), np.zeros(6 * n), np.zeros(nv + 1), z1, idx, idx,
                               np.zeros(nv - 6), 1.0, 1.0, 1.0, 1.0, 1.0)
    interior_box_qp(H, f, np.ones(nv - 6))
    alpha_r = np.zeros(nv)
    alpha_r.flags.writeable = False  # a discrete state's value, as the loop reads it
    integrate_reference_velocity(alpha_r, z1, 1e-3, 0.0, z1, 0, 6)
    base_acceleration(M, z1, z1, z1, np.zeros(nv - 6), np.arange(6, dtype=np.int64), idx)
    sensor_wrenches(np.zeros((n, 6)), X, np.zeros((n, 3)), np.zeros((n, 3)))
    for a in (z1, H, np.zeros(nu)):
        all_finite(a)
    contact_and_com_states(X, z1, J_W, np.zeros((n, 6)), np.zeros((3, nv)), np.zeros(3), np.eye(3),
                           np.zeros(3), np.zeros(3), np.zeros(3), col((3, nv)), np.zeros(3))
    passivity_actuation(M, z1, z1, z1, col((nv, nv)), z1, z1, alpha_r, 1.0, col((nv, nu)), np.ones(nu))
    reference_velocity_update(alpha_r, z1, 1e-3, 0.0, z1, 0, 6)
    difference(alpha_r, z1)
    whole_body_qp_step(J_W, np.zeros((n, 6)), np.zeros(6 * n), np.zeros(nv + 1), z1, idx, idx,
                       np.zeros(nv - 6), 1.0, 1.0, 1.0, 1.0, 1.0, np.ones(nv - 6), M, z1, z1, z1,
                       np.arange(6, dtype=np.int64))
    add_row(np.zeros(6 * n), np.zeros((1, 6 * n)), 0)
    base_rotation_and_rate(np.zeros(2 * nv + 1), 0, nv + 1)
    base_rows_over_mass(M, z1, 3, 1.0)
    perturbed_positions(np.zeros(nv + 1), np.zeros(nv + 1), 1e-6)
    central_difference(M, M, 1e-6)
    finite_inputs(np.zeros(nv + 1 + nv), np.zeros(6 * n), np.zeros(6 * n))
