"""`FeetDampingStabilizer`: the "feet damping" baseline (Murooka et al. RA-L 2021, ref. [23]).

mc_rtc's LIPM stabilizer (``StabilizerTask``) recast as a Drake ``LeafSystem``, built
from the pure-numpy blocks of :mod:`bfc_drake.baseline` (``dcm``, ``zmp_lag``,
``foot_damping``, ``wrench_distribution``).  Section numbers "notes §k" refer to
``docs/modelling_notes.md``.

Per tick (notes §17), with the static reference ``c_ref`` (``cdot_ref = cddot_ref = 0``)
and ``z_ref = (c_ref,x, c_ref,y, zmp_height)``:

1. contact world poses and velocities from the CoM-frame ``contact_states``;
2. measured ZMP of the sum of *all* measured contact wrenches on the plane
   ``z = zmp_height`` (the generalised ZMP; it is the one the LIP obeys when every
   contact carries load); "in the air" (mc_rtc ``checkInTheAir``: no ZMP, no
   damping) if every contact's normal force is below ``min_normal_force``;
3. DCM feedback (:class:`bfc_drake.baseline.dcm.DcmFeedback`): EMA integral (saturated),
   stationary-offset derivative, ``cddot_d``, desired net wrench ``f_d = m (cddot_d + g)``
   with zero moment about the *measured* CoM;
4. distribution QP (:func:`bfc_drake.baseline.wrench_distribution.distribute_wrench`) of the
   desired net wrench over **all** contacts (1-4), at the contacts' initial (target)
   poses as mc_rtc uses its contact targets, moments about the measured CoM, mc_rtc
   weights, pressure-ratio term only for two contacts -> per-contact wrench and CoP
   targets;
5. foot damping on every contact (CoPTask; hands optional, ``damp_hands``): ``omega = A (tau_m - tau_d)`` with
   ``tau_d = (cop_y,d f_z,m, -cop_x,d f_z,m, 0)``, clamped, low-passed
   (``v <- g v + (1 - g) v_new``); foot force difference + vertical drift
   compensation when both feet RF and LF are contacts (velocity along the world
   vertical, so that no frames mix on non-coplanar contacts; notes §14), clamped;
6. outputs (world): ``a_i* = K_c (X_i,0 (-) X_i) + D_c (V_i,ref - V_i)`` per contact,
   linear then angular, with ``V_i,ref = (R_i omega_i, (0, 0, v_i,z))``, ``(-)`` the
   position difference and the axis-sine ``Theta(R_i,0 R_i^T)`` (paper §III.A);
   ``cddot_d``; the distributed wrenches (contact frames); logs.

Hands (3-4 contacts): they are simply more contacts of the same distribution QP
(the ForceColl-like option of notes §15/§17 step 5), with CoP damping like the feet
and no force-difference term; mc_rtc's external-wrench scheme is not implemented.

State and timing.  Discrete state (periodic update every ``period``): the DCM
filter state ``[I_x, I_y, M_x, M_y]``, the filtered foot-damping angular velocity
per contact, and the initial contact poses + static wrenches captured by the
initialization event (a flag tells whether they were captured; before that the
current poses are used).  All outputs come from one cache entry that depends on
the inputs and the discrete state only.  The cache computes the filters advanced
by one period with the current measurement -- the value the periodic update then
stores -- so the outputs use the freshly updated filters as mc_rtc does, and the
evaluation after an update (loggers) is reused by the next tick when the plant
step equals ``period``.  If the plant steps faster than ``period``, the outputs
still follow the inputs at every plant step (each evaluation advances the filters
by one period from the last stored state; only the update stores it).

Inputs before the first plant step: the F/T port reads all zeros; the static
distribution (``m g`` through ``c_ref``, distributed by the same QP) is then used
as the measurement.  Non-finite inputs or results: zero accelerations, the
static wrenches, the state kept, and an event (``events(context)``).

Everything a run changes is in its Context: the discrete state above, the event log
and the memo of the distribution's contact surfaces (`event_log.ContextStore`).  The
``DcmFeedback`` held by the system is scratch: its filter state is set from the
Context before each step and carries nothing from one evaluation to the next.

Choice of ``omega_z`` (pole-placement mode, see :meth:`FeetDampingStabilizer.__init__`).
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from bfc_drake.baseline.dcm import (
    MIN_NET_NORMAL_FORCE,
    DcmFeedback,
    DcmGains,
    omega_lip,
    pole_placement_gains,
)
from bfc_drake.baseline.foot_damping import cop_torque_target, foot_damping, foot_force_difference
from bfc_drake.baseline.wrench_distribution import (
    ANKLE_REG_DIAG,
    ContactSurface,
    WrenchDistributionError,
    distribute_wrench,
)
from bfc_drake.baseline.zmp_lag import ZmpLagEstimate, zmp_lag_from_contact
from bfc_drake.config.schema import FeetDampingConfig
from bfc_drake.math.constants import GRAVITY
from bfc_drake.math.so3 import axis_sine, cross
from bfc_drake.systems.event_log import ContextStore, SystemEventLog
from bfc_drake.systems.sensors import COM_STATE_SIZE, CONTACT_STATE_SIZE

DEFAULT_OMEGA_Z = 10.0
"""ZMP-lag corner frequency of lipm_walking's pole placement [rad/s] (notes §12)."""


class _SurfacesMemo:
    """The distribution's contact surfaces and the initial-pose vector they were built from."""

    def __init__(self):
        self.key = None
        self.surfaces = None


class _Tick:
    """Everything one evaluation computes (the cache entry's value)."""

    __slots__ = (
        "accelerations", "com_acceleration", "wrenches", "log_zmp", "log_dcm_error",
        "dcm_state", "omega_filtered", "init", "ok", "dcm", "distribution", "omega_raw",
        "v_z", "measured_wrenches", "in_the_air", "used_static_wrenches",
    )

    def __init__(self, **kw):
        for k in self.__slots__:
            setattr(self, k, kw.get(k))


class FeetDampingStabilizer(LeafSystem):
    """Feet damping stabilizer: DCM feedback -> wrench distribution -> CoP/foot damping.

    Inputs: ``com_state`` (18), ``contact_states`` (18 n), ``measured_wrenches`` (6 n).
    Outputs: ``desired_contact_accelerations`` (6 n, world, per contact linear then
    angular), ``desired_com_acceleration`` (3, world), ``desired_wrenches`` (6 n,
    (f, tau) per contact in its contact frame), ``log_zmp`` (6: measured ZMP, desired
    ZMP, world), ``log_dcm_error`` (3: xi_ref - xi_m, z = 0).
    """

    def __init__(self, contact_names, mass, com_reference, contact_specs, config=None,
                 period=1e-3, *, contact_kinds, contact_stiffness=None):
        """Build the stabilizer.

        Args:
            contact_names: contacts in port order (RF, LF, RH, LH; 1-4 of them).
            mass: robot mass [kg].
            com_reference: static CoM reference (3,), world.
            contact_specs: name -> (half_x, half_y, mu) of each contact face.
            config: `FeetDampingConfig` (defaults if None).
            period: control period [s] of the periodic update.
            contact_kinds: name -> "sole" or "palm" (the robot's `ContactSpec.kind`): the
                soles are the feet of the ZMP and of omega_z, the palms the hands
                (`config.damp_hands`); a name it lacks is neither.
            contact_stiffness: optional name -> (k_z, c_z, k_rot, c_rot) per contact
                (normal stiffness [N/m] and damping [N·s/m], rotational stiffness
                [N·m/rad] and damping [N·m·s/rad]).

        Choice of omega_z (used by pole placement; always reported in
        ``self.omega_z``, with the diagnostic ``self.zmp_lag``): ``config.omega_z``
        if > 0; else, if ``contact_stiffness`` is given,
        ``zmp_lag.zmp_lag_from_contact`` over the feet (contacts of kind "sole"; all
        contacts if there is none): totals ``sum k_z, sum c_z, sum k_rot,
        sum c_rot``, ``n_contacts`` = number of feet, the smaller of the two CoP
        admittances, ``A_dfz`` (active with exactly two feet), ``dt = period`` and
        ``vel_filter_gain``, CoM height ``c_ref,z - zmp_height``.  The result is the
        slower of the foot-damping CoP lag ``k A / (1 + c A)`` and the force-difference
        lag ``k_z A_dfz / (1 + c_z A_dfz)`` per foot, each slowed by the velocity
        filter's time constant ``-dt / ln(g)``.  Otherwise 10 rad/s (lipm_walking).
        For Table I (a) (per foot 3e4 N/m, 1e3 N·s/m, 400 N·m/rad, 15 N·m·s/rad),
        A = 0.01, A_dfz = 1e-4, period 1 ms: CoP lag 3.48, dfz lag 2.73, with the
        filter omega_z = 2.69 rad/s < omega = 3.55 rad/s; the default poles then need
        k_p = 24, k_i = 186, k_d = 6.3, clipped to mc_rtc's 20, 100, 2.
        """
        super().__init__()
        t0 = time.perf_counter()
        cfg = config if config is not None else FeetDampingConfig()
        self.config = cfg
        self._names = list(contact_names)
        n = len(self._names)
        if not 1 <= n <= 4:
            raise ValueError(f"FeetDampingStabilizer expects 1-4 contacts, got {n}")
        missing = [c for c in self._names if c not in contact_specs]
        if missing:
            raise ValueError(f"contact_specs lacks {missing}")
        if period <= 0.0:
            raise ValueError("period must be positive")
        if len(cfg.A_cop) != 2 or len(cfg.com_task_stiffness) != 3:
            raise ValueError("A_cop needs 2 entries and com_task_stiffness 3")
        self._n = n
        self._period = float(period)
        self._mass = float(mass)
        self._c_ref = np.asarray(com_reference, dtype=float).reshape(3).copy()
        self._z_ref = np.array([self._c_ref[0], self._c_ref[1], cfg.zmp_height])
        self._specs = [tuple(float(v) for v in contact_specs[c]) for c in self._names]
        self.omega = omega_lip(self._c_ref[2] - cfg.zmp_height)

        kinds = [contact_kinds.get(c, "") for c in self._names]
        self._feet = [i for i, k in enumerate(kinds) if k == "sole"]
        self._damped = [i for i, k in enumerate(kinds) if cfg.damp_hands or k != "palm"]
        self._dfz = None  # (index of LF, index of RF) when both feet are contacts
        if "LF" in self._names and "RF" in self._names:
            self._dfz = (self._names.index("LF"), self._names.index("RF"))

        # -- omega_z and the DCM gains -------------------------------------------
        self.zmp_lag: ZmpLagEstimate | None = None
        if contact_stiffness is not None:
            idx = self._feet if self._feet else list(range(n))
            vals = np.array([contact_stiffness[self._names[i]] for i in idx], dtype=float)
            self.zmp_lag = zmp_lag_from_contact(
                float(vals[:, 0].sum()), float(vals[:, 1].sum()), float(vals[:, 2].sum()),
                self._mass, self._c_ref[2] - cfg.zmp_height,
                c_rot_total=float(vals[:, 3].sum()), n_contacts=len(idx),
                A_cop=float(min(cfg.A_cop)),
                A_dfz=cfg.A_dfz if (self._dfz is not None and len(idx) == 2) else 0.0,
                dt=self._period, vel_filter_gain=cfg.vel_filter_gain,
            )
        if cfg.omega_z > 0.0:
            self.omega_z, self.omega_z_source = float(cfg.omega_z), "config"
        elif self.zmp_lag is not None:
            self.omega_z, self.omega_z_source = self.zmp_lag.omega_z, "zmp_lag_from_contact"
        else:
            self.omega_z, self.omega_z_source = DEFAULT_OMEGA_Z, "default"
        if cfg.gains_mode == "explicit":
            gains = DcmGains(cfg.k_p, cfg.k_i, cfg.k_d)
        elif cfg.gains_mode == "pole_placement":
            gains = pole_placement_gains(cfg.alpha, cfg.beta, cfg.gamma, omega=self.omega,
                                         omega_z=self.omega_z, T_i=cfg.T_i)
        else:
            raise ValueError(f"unknown gains_mode {cfg.gains_mode!r} (explicit or pole_placement)")
        self.gains_unclamped = gains
        self.gains = gains.clamped() if cfg.clamp_gains else gains
        self._dcm = DcmFeedback(
            self._mass, self.gains, T_i=cfg.T_i, T_d=cfg.T_d, k_cdot=cfg.k_cdot,
            integral_saturation=cfg.integral_saturation, kp_z=cfg.kp_z, kd_z=cfg.kd_z,
            omega=self.omega,
        )
        self._A = (float(cfg.A_cop[1]), float(cfg.A_cop[0]))  # (A_copY, A_copX) for foot_damping
        K = np.maximum(np.asarray(cfg.com_task_stiffness, dtype=float), 0.0)
        self._K_com, self._D_com = K, 2.0 * np.sqrt(K)
        self._static_fallback = np.tile([0.0, 0.0, self._mass * GRAVITY / n, 0.0, 0.0, 0.0], n)
        self._log = SystemEventLog(self, "FeetDampingStabilizer")
        self._surfaces_memo = ContextStore(self, "contact_surfaces", _SurfacesMemo())

        # -- ports, state, cache --------------------------------------------------
        self._com_in = self.DeclareVectorInputPort("com_state", COM_STATE_SIZE)
        self._contacts_in = self.DeclareVectorInputPort("contact_states", CONTACT_STATE_SIZE * n)
        self._wrench_in = self.DeclareVectorInputPort("measured_wrenches", 6 * n)
        self._xd_dcm = self.DeclareDiscreteState(DcmFeedback.STATE_SIZE)
        self._xd_omega = self.DeclareDiscreteState(3 * n)
        # [flag, (p(3), R(9)) per contact, static wrenches (6 n)]
        self._xd_init = self.DeclareDiscreteState(1 + 18 * n)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        # Unrestricted, as the plant's own step: it runs in the same phase, from the
        # same context, so the outputs it reads are the ones the plant step used.
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            self._period, 0.0,
            lambda context, state: self._update(context, state.get_mutable_discrete_state()))
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        self._tick = self.DeclareCacheEntry(
            "feet_damping_tick",
            ValueProducer(allocate=lambda: AbstractValue.Make(_Tick()), calc=self._calc_tick),
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket()},
        )
        pre = {self._tick.ticket()}
        for name, size, attr in (
            ("desired_contact_accelerations", 6 * n, "accelerations"),
            ("desired_com_acceleration", 3, "com_acceleration"),
            ("desired_wrenches", 6 * n, "wrenches"),
            ("log_zmp", 6, "log_zmp"),
            ("log_dcm_error", 3, "log_dcm_error"),
        ):
            self.DeclareVectorOutputPort(
                name, size, lambda c, o, a=attr: o.SetFromVector(getattr(self._tick.Eval(c), a)),
                prerequisites_of_calc=pre,
            )
        self.build_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ helpers
    @property
    def contact_names(self) -> list[str]:
        return list(self._names)

    def tick(self, context) -> _Tick:
        """The cached per-tick computation (DCM output, distribution result, ...)."""
        return self._tick.Eval(context)

    def dcm_state(self, context) -> np.ndarray:
        """Discrete DCM filter state ``[I_x, I_y, M_x, M_y]``."""
        return context.get_discrete_state(self._xd_dcm).value().copy()

    def filtered_foot_omega(self, context) -> np.ndarray:
        """Discrete filtered foot-damping angular velocities (n, 3), contact frames."""
        return context.get_discrete_state(self._xd_omega).value().reshape(self._n, 3).copy()

    def initial_poses(self, context):
        """Captured initial contact poses [(p, R), ...] (None before capture)."""
        x = context.get_discrete_state(self._xd_init).value()
        if x[0] == 0.0:
            return None
        return [(x[1 + 12 * i:4 + 12 * i].copy(), x[4 + 12 * i:13 + 12 * i].reshape(3, 3).copy())
                for i in range(self._n)]

    def events(self, context) -> list[dict]:
        """The run's events (NaN guards, QP fallbacks, errors) in `context` (this system's)."""
        return self._log.events(context)

    def _contacts(self, poses):
        out = []
        for (p, R), (hx, hy, mu), name in zip(poses, self._specs, self._names, strict=True):
            out.append(ContactSurface(p_W=p, R_WC=R, mu=mu, half_x=hx, half_y=hy,
                                      min_normal_force=self.config.min_normal_force, name=name))
        return out

    def _surfaces(self, context, init) -> list[ContactSurface]:
        """Contact surfaces of the distribution QP at the captured initial poses.

        As in mc_rtc, the QP uses the contacts' target poses (here the initial ones),
        not the measured ones; the moments are about the measured CoM. Memoized per
        Context on the initial-pose vector `init` (a pure function of it): the
        discrete state it comes from is written every tick, so a cache entry on it
        would be rebuilt every tick.
        """
        memo = self._surfaces_memo.get(context)
        key = init.tobytes()
        if key != memo.key:
            n = self._n
            poses = [(init[1 + 12 * i:4 + 12 * i].copy(), init[4 + 12 * i:13 + 12 * i].reshape(3, 3))
                     for i in range(n)]
            memo.surfaces = self._contacts(poses)
            memo.key = key
        return memo.surfaces

    def _measured_zmp(self, poses, W):
        """Measured ZMP of all contact wrenches on z = zmp_height (None below 1 N in total).

        Same formula as `dcm.zmp_from_wrenches` (np.cross is slow per tick).
        """
        h = self.config.zmp_height
        F = np.zeros(3)
        M = np.zeros(3)
        o = np.array([0.0, 0.0, h])
        for i, (p, R) in enumerate(poses):
            f = R @ W[i, :3]
            F += f
            M += cross(p - o, f) + R @ W[i, 3:]
        if F[2] < MIN_NET_NORMAL_FORCE:
            return None
        return np.array([-M[1] / F[2], M[0] / F[2], h])

    def _distribute(self, contacts, w_d, about, zmp_d):
        cfg = self.config
        return distribute_wrench(
            contacts, w_d, about, W_net=cfg.w_net, W_ankle=cfg.w_ankle, W_p=cfg.w_pressure,
            reg_diag=ANKLE_REG_DIAG, zmp_desired_W=zmp_d, feasibility_tol=math.inf,
        )

    def static_distribution(self, poses) -> np.ndarray:
        """Wrenches (6 n, contact frames) holding ``m g`` through ``c_ref`` at these contact poses."""
        w = np.array([0.0, 0.0, self._mass * GRAVITY, 0.0, 0.0, 0.0])
        try:
            res = self._distribute(self._contacts(poses), w, self._c_ref, self._z_ref)
        except (WrenchDistributionError, ValueError):
            return self._static_fallback.copy()
        x = np.concatenate(res.wrenches_local)
        return x if np.all(np.isfinite(x)) else self._static_fallback.copy()

    def _world_contacts(self, com, contacts):
        """World (p, R, v, omega) of each contact from the CoM-frame states (sensors.py)."""
        p_com, v_com = com[0:3], com[3:6]
        R = com[6:15].reshape(3, 3)
        w = com[15:18]
        out = []
        for k in range(self._n):
            s = contacts[CONTACT_STATE_SIZE * k:CONTACT_STATE_SIZE * (k + 1)]
            r = R @ s[0:3]
            out.append((p_com + r, R @ s[3:12].reshape(3, 3),
                        v_com + cross(w, r) + R @ s[12:15], w + R @ s[15:18]))
        return out

    # --------------------------------------------------------------- per tick
    def _calc_tick(self, context, value):
        value.set_value(self._compute(context))

    def _safe_tick(self, context, kind, detail) -> _Tick:
        self._log.record(context, kind, detail)
        n = self._n
        xd_init = context.get_discrete_state(self._xd_init).value()
        static = xd_init[1 + 12 * n:]
        if xd_init[0] == 0.0 or not np.all(np.isfinite(static)):
            static = self._static_fallback
        dcm_state = context.get_discrete_state(self._xd_dcm).value()
        omega = context.get_discrete_state(self._xd_omega).value()
        if not np.all(np.isfinite(dcm_state)):
            dcm_state = np.zeros_like(dcm_state)
        if not np.all(np.isfinite(omega)):
            omega = np.zeros_like(omega)
        return _Tick(
            accelerations=np.zeros(6 * n), com_acceleration=np.zeros(3), wrenches=static.copy(),
            log_zmp=np.concatenate([self._z_ref, self._z_ref]), log_dcm_error=np.zeros(3),
            dcm_state=dcm_state.copy(), omega_filtered=omega.copy(), init=xd_init.copy(), ok=False,
        )

    def _compute(self, context) -> _Tick:
        cfg = self.config
        n = self._n
        com = self._com_in.Eval(context)
        cs = self._contacts_in.Eval(context)
        wr = self._wrench_in.Eval(context)
        if not (np.all(np.isfinite(com)) and np.all(np.isfinite(cs)) and np.all(np.isfinite(wr))):
            return self._safe_tick(context, "nan_guard", "non-finite input; zero accelerations, "
                                   "static wrenches, state kept")
        try:
            return self._compute_finite(context, com, cs, wr, cfg, n)
        except (WrenchDistributionError, ValueError, np.linalg.LinAlgError) as exc:
            return self._safe_tick(context, "error", f"{type(exc).__name__}: {exc}")

    def _compute_finite(self, context, com, cs, wr, cfg, n) -> _Tick:
        c, cd = com[0:3], com[3:6]
        world = self._world_contacts(com, cs)
        poses = [(p, R) for p, R, _, _ in world]

        # Initial poses and static wrenches: captured state, or the current poses.
        xd_init = context.get_discrete_state(self._xd_init).value()
        if xd_init[0] != 0.0:
            init = xd_init.copy()
            poses0 = [(init[1 + 12 * i:4 + 12 * i], init[4 + 12 * i:13 + 12 * i].reshape(3, 3))
                      for i in range(n)]
            static = init[1 + 12 * n:]
        else:
            static = self.static_distribution(poses)
            init = np.concatenate([[1.0]] + [np.concatenate([p, R.ravel()]) for p, R in poses]
                                  + [static])
            poses0 = poses

        # Measured wrenches (the static ones before the first plant step).
        used_static = not np.any(wr)
        w_meas = static.copy() if used_static else wr.copy()
        W = w_meas.reshape(n, 6)
        # "In the air" as mc_rtc checkInTheAir: every contact below min_normal_force.
        in_air = bool(np.all(W[:, 2] < cfg.min_normal_force))
        zmp_m = None if in_air else self._measured_zmp(poses, W)

        # DCM feedback, filters advanced by one period with this measurement.
        dcm = self._dcm
        dcm.set_state(context.get_discrete_state(self._xd_dcm).value())
        zero = np.zeros(3)
        out = dcm.step(self._period, c, cd, zmp_m, self._c_ref, zero, zero, self._z_ref)
        dcm_next = dcm.get_state()

        # Distribution QP of the desired net wrench, moments about the measured CoM.
        w_d = np.concatenate([out.force_desired, out.moment_about_com])
        dist = None
        try:
            dist = self._distribute(self._surfaces(context, init), w_d, c, out.zmp_desired)
            w_des = np.concatenate(dist.wrenches_local)
            cops = dist.cops_local
        except WrenchDistributionError as exc:
            self._log.record(context, "qp_fallback", f"{exc}; static wrenches used")
            w_des = static.copy()
            cops = [None] * n
        Wd = w_des.reshape(n, 6)

        # Foot damping (CoPTask), filtered; force difference + vertical drift (feet).
        omega_prev = context.get_discrete_state(self._xd_omega).value().reshape(n, 3)
        omega_raw = np.zeros((n, 3))
        if not in_air:
            for i in self._damped:
                cop = cops[i] if cops[i] is not None else np.zeros(2)
                tau_d = cop_torque_target(cop, W[i, 2])
                omega_raw[i] = foot_damping(W[i, 3:], tau_d, self._A, cfg.max_angular_velocity)
        g = cfg.vel_filter_gain
        omega_f = g * omega_prev + (1.0 - g) * omega_raw
        v_z = np.zeros(n)
        if self._dfz is not None and not in_air:
            iL, iR = self._dfz
            vL, vR = foot_force_difference(
                Wd[iL, 2], Wd[iR, 2], W[iL, 2], W[iR, 2],
                poses0[iL][0][2], poses0[iR][0][2], poses[iL][0][2], poses[iR][0][2],
                A_dfz=cfg.A_dfz, D_dfz=cfg.D_dfz, f_vdc=cfg.f_vdc,
            )
            vmax = cfg.max_linear_velocity
            v_z[iL], v_z[iR] = np.clip(vL, -vmax, vmax), np.clip(vR, -vmax, vmax)

        # Desired contact accelerations (world): K_c (X_0 (-) X) + D_c (V_ref - V).
        Kc, Dc = cfg.contact_task_stiffness, cfg.contact_task_damping
        acc = np.empty(6 * n)
        for i, ((p, R, v, w), (p0, R0)) in enumerate(zip(world, poses0, strict=True)):
            v_ref = np.array([0.0, 0.0, v_z[i]])
            acc[6 * i:6 * i + 3] = Kc * (p0 - p) + Dc * (v_ref - v)
            acc[6 * i + 3:6 * i + 6] = Kc * axis_sine(R0 @ R.T) + Dc * (R @ omega_f[i] - w)

        com_acc = self._K_com * (self._c_ref - c) - self._D_com * cd
        if cfg.com_add_dcm:
            com_acc = com_acc + out.com_ddot_desired
        zmp_d = out.zmp_desired if out.zmp_desired is not None else np.array(
            [c[0], c[1], cfg.zmp_height])
        zmp_log = zmp_m if zmp_m is not None else np.array([c[0], c[1], cfg.zmp_height])
        tick = _Tick(
            accelerations=acc, com_acceleration=com_acc, wrenches=w_des,
            log_zmp=np.concatenate([zmp_log, zmp_d]), log_dcm_error=out.dcm_error.copy(),
            dcm_state=dcm_next, omega_filtered=omega_f.ravel(), init=init, ok=True, dcm=out,
            distribution=dist, omega_raw=omega_raw, v_z=v_z, measured_wrenches=w_meas,
            in_the_air=in_air, used_static_wrenches=used_static,
        )
        # One sum: NaN and inf propagate (inf - inf is NaN).
        total = (acc.sum() + com_acc.sum() + w_des.sum() + tick.log_zmp.sum() + dcm_next.sum()
                 + omega_f.sum())
        if not math.isfinite(float(total)):
            return self._safe_tick(context, "nan_guard", "non-finite result; safe output")
        return tick

    # ----------------------------------------------------------------- events
    def _initialize(self, context, discrete_state):
        """Capture the initial contact poses and the static wrenches; zero the filters."""
        n = self._n
        com = self._com_in.Eval(context)
        cs = self._contacts_in.Eval(context)
        discrete_state.set_value(self._xd_dcm, np.zeros(DcmFeedback.STATE_SIZE))
        discrete_state.set_value(self._xd_omega, np.zeros(3 * n))
        if not (np.all(np.isfinite(com)) and np.all(np.isfinite(cs))):
            self._log.record(context, "nan_guard", "non-finite input at initialization; "
                             "initial poses captured at the first finite tick")
            discrete_state.set_value(self._xd_init, np.zeros(1 + 18 * n))
            return
        poses = [(p, R) for p, R, _, _ in self._world_contacts(com, cs)]
        static = self.static_distribution(poses)
        discrete_state.set_value(self._xd_init, np.concatenate(
            [[1.0]] + [np.concatenate([p, R.ravel()]) for p, R in poses] + [static]))

    def _update(self, context, discrete_state):
        tick = self._tick.Eval(context)
        discrete_state.set_value(self._xd_dcm, tick.dcm_state)
        discrete_state.set_value(self._xd_omega, tick.omega_filtered)
        if tick.ok:
            discrete_state.set_value(self._xd_init, tick.init)
