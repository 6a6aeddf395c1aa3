"""`BalanceForceController` (paper §IV): balance and force control in one LQR loop.

At build time, from the controller plant at the initial posture: the single rigid
body (mass, inertia about the CoM in the base frame), the contacts' poses and the
believed stiffness and damping (identified value × (1 − error), paper §V) give the
static equilibrium x*, A, B (eq. 14), M (eq. 19), N, A_y, B_y (eqs. 20–21) and the
LQR gain K (eq. 22); see `bfc_drake.bfc.design.design_balance_force_controller`.

Per tick: x from the estimator (eq. 6), z from the F/T readings (eq. 15),
y^Δ = (I − W) x^Δ + W z^Δ (eq. 16), and u = u* − K y^Δ, the desired contact
accelerations in the CoM frame (eq. 7) for the whole-body QP.
"""

import time
from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import LeafSystem

from bfc_drake.bfc.design import design_balance_force_controller, with_free_contacts
from bfc_drake.bfc.friction_split import min_friction_wrenches
from bfc_drake.bfc.load_weighted_split import load_weighted_wrenches
from bfc_drake.bfc.model import ReducedContact, ReducedState
from bfc_drake.math.compiled_kernels import all_finite
from bfc_drake.math.compiled_kernels import blended_error as compiled_blended_error
from bfc_drake.robot.contact_model import controller_stiffness_matrices
from bfc_drake.robot.record import ContactSpec
from bfc_drake.systems.event_log import SystemEventLog
from bfc_drake.systems.sensors import COM_STATE_SIZE, CONTACT_STATE_SIZE, biased_positions


def blended_error_arguments(gains) -> tuple:
    """x*, z* and the blend of `gains` as `compiled_kernels.blended_error` takes them."""
    xs, m = gains.x_star, gains.model
    return (xs.p_com, xs.v_com, gains.RT_star, xs.omega, xs.p_c, gains.RcbT_star, xs.v_c, xs.omega_cb,
            m.K_fp_inv, m.K_tp_inv, gains.zf_star, gains.zt_star, np.asarray(gains.W, float),
            np.asarray(gains.z_index, np.int64))


def single_rigid_body(plant, q0, base_body: str):
    """(mass, inertia about the CoM in the base frame, p_com, R_base) at q0 (§III.C), of
    the robot whose floating base is `base_body` (the bodies of its model instance)."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    base = plant.GetBodyByName(base_body)
    bodies = [b for b in plant.GetBodyIndices(base.model_instance())]
    M_Bo_B = plant.CalcSpatialInertia(ctx, base.body_frame(), bodies)
    mass = M_Bo_B.get_mass()
    p_BoScm_B = M_Bo_B.get_com()
    I_B = M_Bo_B.Shift(p_BoScm_B).CalcRotationalInertia().CopyToFullMatrix3()
    X_WB = base.EvalPoseInWorld(ctx)
    p_com = plant.CalcCenterOfMassPositionInWorld(ctx)
    return mass, I_B, p_com, X_WB.rotation().matrix(), ctx


class BalanceForceController(LeafSystem):
    """Desired contact accelerations u = u* − K y^Δ (eqs. 15–22)."""

    EVENT_SOURCE = "BalanceForceController"  # the "system" of its events

    def __init__(self, controller_plant, contacts: Sequence[ContactSpec], base_body: str, q0,
                 contact_stiffness, contact_friction, model_error, config,
                 base_rpy_bias_deg=(0.0, 0.0, 0.0), split: str = "least_norm",
                 split_cop_margin: float = 0.0, split_min_normal_force: float = 0.0,
                 split_weights=None, free_contacts=None, split_load=None):
        """`contacts`: the robot's `ContactSpec`s of the contacts, in order (their frames and
        faces); `base_body`: its floating base.
        `split`: the scenario's (`least_norm`: eq. 14's equilibrium wrenches by
        `bfc.equilibrium.distribute_wrenches`, weighted by `split_weights` (None: its
        default); `min_friction`: by `friction_split.min_friction_wrenches`, the CoP
        regions shrunk by `split_cop_margin`, f_z ≥ `split_min_normal_force`).
        `split_load`: a `bfc.load_weighted_split.LoadWeighting`: with `least_norm`, the
        tangential weights follow the contacts' loads (None or inactive: the least-norm split).
        `free_contacts`: {name: height (m)} of contacts that start free, that far above their
        sites (a motion adds them): the design is the loaded contacts', in the layout of all
        (`bfc.design.with_free_contacts`)."""
        super().__init__()
        t0 = time.perf_counter()
        self._split = split
        self.split_weights = None if split_weights is None else tuple(float(v) for v in split_weights)
        self.split_load = split_load if split_load is not None and split_load.active else None
        self._contacts = list(contacts)
        self._names = [c.name for c in self._contacts]
        n = len(self._names)
        # The reference is the initial state as the controller estimates it: with an
        # orientation bias, x* is biased too (a real robot knows no better).
        q0 = biased_positions(controller_plant, q0, base_rpy_bias_deg, base_body)
        mass, inertia, p_com, R, ctx = single_rigid_body(controller_plant, q0, base_body)
        specs = []
        for spec in self._contacts:
            name = spec.name
            X_WC = controller_plant.GetFrameByName(spec.frame).CalcPoseInWorld(ctx)
            K = controller_stiffness_matrices(
                contact_stiffness[name], model_error.stiffness, model_error.damping,
                model_error.rotational_stiffness, model_error.rotational_damping,
                tangential_ratio=config.tangential_stiffness_ratio,
            )
            specs.append(ReducedContact(
                name=name, position=X_WC.translation(), rotation=X_WC.rotation().matrix(),
                mu=contact_friction[name], half_size=spec.half_size, **K,
            ))
        free = {self._names.index(k): float(h) for k, h in (free_contacts or {}).items()}
        loaded = [c for i, c in enumerate(specs) if i not in free]
        desired = None
        if split == "min_friction":
            desired = min_friction_wrenches(
                mass, p_com, [c.position for c in loaded], [c.rotation for c in loaded],
                [c.mu for c in loaded], [c.half_size for c in loaded], cop_margin=split_cop_margin,
                min_normal_force=split_min_normal_force)
        elif self.split_load is not None:
            desired = load_weighted_wrenches(mass, p_com, loaded, self.split_load, self.split_weights)
        weights = dict(Q_com=tuple(config.q_com), Q_c=tuple(config.q_contact), P=config.p_contact,
                       w_f=tuple(config.w_f), w_t=tuple(config.w_t))
        self.gains = design_balance_force_controller(
            mass, inertia, p_com, R, loaded, desired_wrenches=desired, wrench_weights=self.split_weights,
            **weights)
        if free:
            self.gains = with_free_contacts(self.gains, specs, free, **weights)
        self.build_time_s = time.perf_counter() - t0
        self._log = SystemEventLog(self, self.EVENT_SOURCE)
        self._n = n
        self._com_in = self.DeclareVectorInputPort("com_state", COM_STATE_SIZE)
        self._contacts_in = self.DeclareVectorInputPort("contact_states", CONTACT_STATE_SIZE * n)
        self._wrench_in = self.DeclareVectorInputPort("measured_wrenches", 6 * n)
        ny = self.gains.K.shape[1]
        inputs = {self.all_input_ports_ticket()}
        # y^Δ once per tick, for u and for the log (output ports are cached). u's
        # prerequisites: the inputs, and what a subclass adds (`u_prerequisites`).
        self.DeclareVectorOutputPort("desired_contact_accelerations", 6 * n, self._calc_u,
                                     prerequisites_of_calc=inputs | self.u_prerequisites())
        self._y_port = self.DeclareVectorOutputPort("log_y_delta", ny, self._calc_y,
                                                    prerequisites_of_calc=inputs)

    def u_prerequisites(self) -> set:
        """Tickets u depends on beyond the inputs (none: u is a function of them); a
        subclass whose u reads its state or the time returns theirs."""
        return set()

    def events(self, context) -> list[dict]:
        """The run's events (NaN guards) in `context` (this system's)."""
        return self._log.events(context)

    def blended_error(self, com_state, contact_states, wrenches) -> np.ndarray:
        """y^Δ (eq. 16) from the estimator's and the sensors' vectors: `bfc.design.
        blended_error`'s arithmetic, compiled (`compiled_kernels.blended_error`)."""
        return compiled_blended_error(com_state, contact_states, wrenches, *self._blend_args)

    @property
    def gains(self):
        """The design (`bfc.design.BalanceForceGains`); setting it (the constrained BFC
        redesigns its reference) also sets the compiled y^Δ's arguments."""
        return self._gains

    @gains.setter
    def gains(self, gains):
        self._gains = gains
        self._blend_args = blended_error_arguments(gains)

    def _state(self, context) -> ReducedState:
        return ReducedState.from_array(
            np.concatenate([self._com_in.Eval(context), self._contacts_in.Eval(context)])
        )

    def _wrenches(self, context) -> np.ndarray:
        return self._wrench_in.Eval(context).reshape(self._n, 6)

    def _calc_y(self, context, output):
        output.SetFromVector(self.blended_error(self._com_in.Eval(context), self._contacts_in.Eval(context),
                                                self._wrench_in.Eval(context)))

    def _calc_u(self, context, output):
        wr = self._wrench_in.Eval(context)
        if not np.count_nonzero(wr):
            # The reaction port reads zero before the first plant step: use the
            # equilibrium wrenches rather than "no force at all".
            y = self.blended_error(self._com_in.Eval(context), self._contacts_in.Eval(context),
                                   self.gains.wrenches_local.reshape(-1))
        else:
            y = self._y_port.Eval(context)
        u = self.gains.u_star - self.gains.K @ y
        if not all_finite(u):
            self._log.record(context, "nan_guard", "non-finite u; output u*")
            u = self.gains.u_star.copy()
        output.SetFromVector(u)
