"""The balance-force controller along a moving reference (§VI): K(t) two ways, and its loop.

§VI: "more dynamic cases require an adaptation through a linearization around a
time-dependent reference trajectory, using the same architecture". Around the reference
x*(t), u*(t) of ``bfc.motion.reference`` the error dynamics (eq. 14) are time-varying,

    ẋ^Δ = A(t) x^Δ + B(t) u^Δ,   A(t), B(t) = linearize_analytic(model, x*(t), u*(t))

plus one term of a moving reference: the contacts' reference orientations turn
(ω*_c,b ≠ 0), so d/dt Θ(R_cb R*_cbᵀ) = ω^Δ + S(ω*) Θ at first order where
``error_rate`` (x* held fixed) has ½ S(ω*) (``moving_reference_correction``). The
blend of eqs. (16)–(21), y^Δ = N(t) x^Δ with N = I − W + W M(t), gives

    ẏ^Δ = A_y(t) y^Δ + B_y(t) u^Δ,   A_y = (N A + Ṅ) N⁻¹,  B_y = N B,

the paper's A_y = N A N⁻¹ (eq. 21) at each sample (``design.blended_system``) plus Ṅ N⁻¹
(``include_blend_rate``; Ṅ by differences over the samples). Two gains for u = u* − K y^Δ:

* ``time_varying_lqr``: the finite-horizon LQR of the cost of eq. (22) on [t_0, t_f]:
  the Riccati differential equation −Ṡ = A_yᵀS + S A_y − S B_y P⁻¹ B_yᵀ S + Q,
  integrated backward from S(t_f) = the algebraic Riccati solution at the final point
  (an equilibrium: the reference ends at rest), K(t) = P⁻¹ B_yᵀ S(t). ``method="drake"``:
  Drake's ``FiniteHorizonLinearQuadraticRegulator`` on a ``TrajectoryAffineSystem`` whose
  A(t), B(t) are the sampled A_y, B_y (first-order hold); ``"scipy"``: the same equation
  with ``solve_ivp``. Both agree (tests).
* ``scheduled_gains``: the static design (eqs. 14–22, as ``design_balance_force_controller``)
  at a grid of static equilibria along each segment of the path (every `fraction_step` of
  the way), K interpolated linearly in the segment's fraction s(τ).

Both return the static gain before and after the path. ``simulate_tracking`` closes the
loop on the reduced model (bfc/model.py's dynamics, RK4) with a zero-order hold per
control period, for the comparison in diagrams/motion_gain_study.py.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from bfc_drake.bfc.design import BalanceForceGains, blended_system
from bfc_drake.bfc.linearization import blend_jacobian_analytic, blend_measurement, linearize_analytic
from bfc_drake.bfc.load_weighted_split import load_scheduled_input_weights
from bfc_drake.bfc.model import (
    _NC,
    _NCOM,
    C_R,
    ReducedModel,
    ReducedState,
    contact_wrenches,
    error,
    rk4_step,
    state_from_world,
)
from bfc_drake.bfc.motion.reference import MotionReference, ReferenceSample
from bfc_drake.math.lqr import continuous_lqr
from bfc_drake.math.so3 import skew

__all__ = [
    "BlendedLqrWeights", "BlendedLinearization", "moving_reference_correction", "linearize_along",
    "StaticGain", "TimeVaryingLqrGains", "ScheduledGains", "static_gain_at", "time_varying_lqr",
    "scheduled_gains", "reference_blend_vector", "blended_error_along", "TrackingRun", "simulate_tracking",
]


@dataclass(frozen=True)
class BlendedLqrWeights:
    """Q, P of eq. (22) and the diagonal of W (eqs. 17–18), as the static design holds them."""

    Q: np.ndarray
    P: np.ndarray
    w_diag: np.ndarray

    @classmethod
    def from_gains(cls, gains: BalanceForceGains) -> BlendedLqrWeights:
        return cls(np.array(gains.Q), np.array(gains.P), np.array(gains.W))


@dataclass
class BlendedLinearization:
    """Samples (T,) of A, B (eq. 14), M (eq. 19), N, Ṅ and A_y, B_y (eqs. 20–21)."""

    times: np.ndarray
    A: np.ndarray
    B: np.ndarray
    M: np.ndarray
    N: np.ndarray
    N_rate: np.ndarray
    A_y: np.ndarray
    B_y: np.ndarray


def moving_reference_correction(A: np.ndarray, x_star: ReducedState) -> np.ndarray:
    """A + ½ S(ω*) on each orientation block whose reference turns (module docstring)."""
    A = A.copy()
    A[6:9, 6:9] += 0.5 * skew(x_star.omega)
    for i in range(x_star.n_contacts):
        b = _NCOM + _NC * i + C_R
        A[b:b + 3, b:b + 3] += 0.5 * skew(x_star.omega_cb[i])
    return A


def _blended_at(model: ReducedModel, x_star: ReducedState, u_star, w_diag):
    A, B = linearize_analytic(model, x_star, u_star)
    A = moving_reference_correction(A, x_star)
    M = blend_jacobian_analytic(model, x_star)
    N, A_y, B_y = blended_system(A, B, M, w_diag)
    return A, B, M, N, A_y, B_y


def linearize_along(reference: MotionReference, times: Sequence[float], weights: BlendedLqrWeights,
                    include_blend_rate: bool = True,
                    samples: Sequence[ReferenceSample] | None = None) -> BlendedLinearization:
    """A(t), B(t), M(t), N(t) and A_y(t), B_y(t) at `times` (module docstring)."""
    times = np.asarray(times, float)
    if samples is None:
        samples = [reference.sample(t) for t in times]
    parts = [_blended_at(reference.model, s.x_star, s.u_star, weights.w_diag) for s in samples]
    A, B, M, N, A_y0, B_y = (np.stack(p) for p in zip(*parts, strict=True))
    N_rate = np.gradient(N, times, axis=0) if include_blend_rate and len(times) > 1 else np.zeros_like(N)
    A_y = A_y0 + N_rate @ np.linalg.inv(N)
    return BlendedLinearization(times, A, B, M, N, N_rate, A_y, B_y)


# --------------------------------------------------------------------------- gains

@dataclass
class StaticGain:
    """Today's BFC: one K (eq. 22) at every t."""

    K: np.ndarray
    design_time_s: float = 0.0
    label: str = "static"

    def gain(self, t: float) -> np.ndarray:
        return self.K


@dataclass
class TimeVaryingLqrGains:
    """K(t) (and S(t)) of the finite-horizon LQR on a time grid, linear in between; the static
    K at the start before it and at the end after it (where the Riccati solution starts)."""

    times: np.ndarray
    K: np.ndarray                   # (T, 6n, n_y)
    S: np.ndarray                   # (T, n_y, n_y)
    K_before: np.ndarray
    K_after: np.ndarray
    linearization: BlendedLinearization
    design_time_s: dict = field(default_factory=dict)
    method: str = "drake"
    label: str = "TVLQR"

    def gain(self, t: float) -> np.ndarray:
        ts = self.times
        if t < ts[0]:
            return self.K_before
        if t >= ts[-1]:
            return self.K_after
        k = int(np.searchsorted(ts, t, side="right") - 1)
        a = (t - ts[k]) / (ts[k + 1] - ts[k])
        return (1.0 - a) * self.K[k] + a * self.K[k + 1]


@dataclass
class ScheduledGains:
    """Static designs at `fractions` of each segment (``grid[k][j]``), linear in the fraction."""

    reference: MotionReference
    fractions: np.ndarray
    grid: list[list[np.ndarray]]
    K_before: np.ndarray
    K_after: np.ndarray
    n_designs: int
    design_time_s: float = 0.0
    label: str = "scheduled"

    def gain(self, t: float) -> np.ndarray:
        path = self.reference.path
        if t < path.start_time:
            return self.K_before
        if t >= path.end_time:
            return self.K_after
        s = path.sample(t)
        Ks = self.grid[s.segment]
        if len(Ks) == 1:
            return Ks[0]
        j = int(min(np.searchsorted(self.fractions, s.fraction, side="right") - 1, len(self.fractions) - 2))
        a = (s.fraction - self.fractions[j]) / (self.fractions[j + 1] - self.fractions[j])
        return (1.0 - a) * Ks[j] + a * Ks[j + 1]


def static_gain_at(reference: MotionReference, weights: BlendedLqrWeights, com
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(K, S) of the static design (eqs. 14–22) at the equilibrium with the CoM at `com`; with
    the reference's `load_weighting` and its `input_power`, the light contacts' tangential
    inputs weighted up (``load_weighted_split.load_scheduled_input_weights``)."""
    pos, rot, wrenches = reference.static_contact_poses(com)
    state = state_from_world(np.asarray(com, float), np.zeros(3), reference.base_rotation, np.zeros(3),
                             pos, rot)
    *_, A_y, B_y = _blended_at(reference.model, state, np.zeros(6 * reference.model.n_contacts),
                               weights.w_diag)
    P = load_scheduled_input_weights(weights.P, wrenches, rot, reference.base_rotation,
                                     getattr(reference, "load_weighting", None))
    return continuous_lqr(A_y, B_y, weights.Q, P)


def _grid(reference: MotionReference, step: float) -> np.ndarray:
    n = max(1, int(np.ceil((reference.end_time - reference.start_time) / step)))
    return np.linspace(reference.start_time, reference.end_time, n + 1)


def _riccati_scipy(lin: BlendedLinearization, Q, P, S_final, out_times, rtol):
    ts = lin.times
    P_inv = np.linalg.inv(P)
    n = Q.shape[0]

    def interp(X, t):
        k = int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 2))
        a = (t - ts[k]) / (ts[k + 1] - ts[k])
        return (1.0 - a) * X[k] + a * X[k + 1]

    def rhs(t, s):
        S = s.reshape(n, n)
        Ay, By = interp(lin.A_y, t), interp(lin.B_y, t)
        SB = S @ By
        return -(Ay.T @ S + S @ Ay - SB @ P_inv @ SB.T + Q).reshape(-1)

    sol = solve_ivp(rhs, (ts[-1], ts[0]), S_final.reshape(-1), method="DOP853", rtol=rtol,
                    atol=1e-3 * rtol * np.abs(S_final).max(), dense_output=True)
    if not sol.success:
        raise RuntimeError(f"the Riccati differential equation failed to integrate: {sol.message}")
    S = np.stack([sol.sol(t).reshape(n, n) for t in out_times])
    S = 0.5 * (S + np.swapaxes(S, 1, 2))
    B = np.stack([interp(lin.B_y, t) for t in out_times])
    return S, P_inv @ np.swapaxes(B, 1, 2) @ S


def _riccati_drake(lin: BlendedLinearization, Q, P, S_final, out_times, rtol):
    from pydrake.systems.controllers import (
        FiniteHorizonLinearQuadraticRegulator,
        FiniteHorizonLinearQuadraticRegulatorOptions,
    )
    from pydrake.systems.primitives import TrajectoryAffineSystem
    from pydrake.trajectories import PiecewisePolynomial

    n, m = lin.B_y.shape[1:]
    const = PiecewisePolynomial
    system = TrajectoryAffineSystem(
        PiecewisePolynomial.FirstOrderHold(lin.times, list(lin.A_y)),
        PiecewisePolynomial.FirstOrderHold(lin.times, list(lin.B_y)),
        const(np.zeros((n, 1))), const(np.zeros((1, n))), const(np.zeros((1, m))), const(np.zeros((1, 1))),
        0.0)
    context = system.CreateDefaultContext()
    system.get_input_port(0).FixValue(context, np.zeros(m))
    options = FiniteHorizonLinearQuadraticRegulatorOptions()
    options.Qf = S_final
    options.x0 = const(np.zeros((n, 1)))
    options.u0 = const(np.zeros((m, 1)))
    options.simulator_config.integration_scheme = "runge_kutta5"
    options.simulator_config.accuracy = rtol
    result = FiniteHorizonLinearQuadraticRegulator(system, context, lin.times[0], lin.times[-1], Q, P,
                                                   options)
    S = np.stack([result.S.value(t) for t in out_times])
    K = np.stack([result.K.value(t) for t in out_times])
    return 0.5 * (S + np.swapaxes(S, 1, 2)), K


def time_varying_lqr(reference: MotionReference, weights: BlendedLqrWeights, *, sample_step: float = 0.01,
                     gain_step: float = 0.002, method: str = "drake", include_blend_rate: bool = True,
                     rtol: float = 1e-8) -> TimeVaryingLqrGains:
    """The finite-horizon LQR along the reference (module docstring) on [start, end] of it.

    `sample_step`: the linearization's samples (A_y, B_y linear in between); `gain_step`:
    the grid K(t) is stored on; `rtol`: the Riccati integrator's relative accuracy.
    """
    if method not in ("drake", "scipy"):
        raise ValueError(f"unknown Riccati method {method!r}; choose 'drake' or 'scipy'")
    t0 = time.perf_counter()
    lin = linearize_along(reference, _grid(reference, sample_step), weights, include_blend_rate)
    t1 = time.perf_counter()
    path = reference.path
    K_after, S_final = static_gain_at(reference, weights, path.positions[-1])
    K_before, _ = static_gain_at(reference, weights, path.positions[0])
    t2 = time.perf_counter()
    out = _grid(reference, gain_step)
    solve = _riccati_drake if method == "drake" else _riccati_scipy
    S, K = solve(lin, weights.Q, weights.P, S_final, out, rtol)
    t3 = time.perf_counter()
    return TimeVaryingLqrGains(out, K, S, K_before, K_after, lin,
                               dict(linearization=t1 - t0, end_points=t2 - t1, riccati=t3 - t2,
                                    total=t3 - t0),
                               method)


def scheduled_gains(reference: MotionReference, weights: BlendedLqrWeights,
                    fraction_step: float = 0.1) -> ScheduledGains:
    """Static designs every `fraction_step` of each segment's way, shared where points repeat."""
    if not 0.0 < fraction_step <= 1.0:
        raise ValueError(f"fraction_step must lie in (0, 1], got {fraction_step}")
    t0 = time.perf_counter()
    fr = np.linspace(0.0, 1.0, int(round(1.0 / fraction_step)) + 1)
    cache: dict[tuple, np.ndarray] = {}

    def at(p: np.ndarray) -> np.ndarray:
        key = tuple(np.round(p, 12))
        if key not in cache:
            cache[key] = static_gain_at(reference, weights, p)[0]
        return cache[key]

    path = reference.path
    grid = []
    for k in range(path.n_segments):
        a, b = path.segment_endpoints(k)
        if np.allclose(a, b, rtol=0.0, atol=1e-12):
            grid.append([at(a)])
        else:
            grid.append([at(a + f * (b - a)) for f in fr])
    return ScheduledGains(reference, fr, grid, at(path.positions[0]), at(path.positions[-1]), len(cache),
                          time.perf_counter() - t0)


# --------------------------------------------------------------------------- the loop on the reduced model

def reference_blend_vector(model: ReducedModel, sample: ReferenceSample) -> np.ndarray:
    """z*(t) of eq. (15): the reference's own wrenches, scaled (``blend_measurement``)."""
    return blend_measurement(sample.x_star, sample.wrenches_local, model)


def blended_error_along(model: ReducedModel, sample: ReferenceSample, x: ReducedState, measured_wrenches,
                        w_diag: np.ndarray, z_star: np.ndarray | None = None) -> np.ndarray:
    """y^Δ(t) = (I − W) x^Δ + W z^Δ (eq. 16) about the reference sample (the believed `model`)."""
    zs = reference_blend_vector(model, sample) if z_star is None else z_star
    xd = error(x, sample.x_star)
    zd = blend_measurement(x, measured_wrenches, model) - zs
    return (1.0 - w_diag) * xd + w_diag * zd


@dataclass
class TrackingRun:
    """A closed loop on the reduced model: times, states, the true contact wrenches (contact frames)."""

    times: np.ndarray
    states: list
    wrenches_local: np.ndarray
    com: np.ndarray
    com_reference: np.ndarray

    @property
    def com_error(self) -> np.ndarray:
        return np.linalg.norm(self.com - self.com_reference, axis=1)


def simulate_tracking(plant_model: ReducedModel, controller_model: ReducedModel,
                      samples: Sequence[ReferenceSample], gains, w_diag: np.ndarray, x0: ReducedState,
                      dt: float) -> TrackingRun:
    """u_k = u*(t_k) − K(t_k) y^Δ(t_k), held over [t_k, t_k + dt) (one control period), on the
    `plant_model` (RK4), y^Δ from the plant's wrenches as F/T readings, the blend and x* on
    the believed `controller_model`. `samples` are the reference at t_k = samples[k].time."""
    x = x0
    states, wrenches, com = [x0], [], [x0.p_com.copy()]
    z_stars = [reference_blend_vector(controller_model, s) for s in samples]
    for k, s in enumerate(samples[:-1]):
        w = contact_wrenches(plant_model, x, "contact")
        wrenches.append(w)
        y = blended_error_along(controller_model, s, x, w, w_diag, z_stars[k])
        u = s.u_star - gains.gain(s.time) @ y
        x = rk4_step(plant_model, x, dt, u, s.time)
        if not np.all(np.isfinite(x.p_com)):
            break
        states.append(x)
        com.append(x.p_com.copy())
    wrenches.append(contact_wrenches(plant_model, x, "contact"))
    k = len(states)
    return TrackingRun(np.array([s.time for s in samples[:k]]), states, np.stack(wrenches), np.stack(com),
                       np.stack([s.x_star.p_com for s in samples[:k]]))
