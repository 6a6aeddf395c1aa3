"""`PassivityTorqueController` (paper eq. 2 with eq. 24, ref. [21]).

    τ = [M α̇_r + C α + G − Jᵀ F_measured]_joints + [(C + λ M)(α_r − α)]_joints,

where α_r integrates α̇_r (started at the measured α; with `reset_base_reference` its
unactuated base part follows the measured base velocity, since it cannot be tracked
and its integral drifts) and C is a Coriolis matrix with
C α = bias and Ṁ − 2C skew (`RobotKinematics.coriolis_matrix`), as the passivity
argument for δτ needs. Drake writes eq. (2) as M v̇ + C v = τ_g + Bu + Jᵀ F, so G = −τ_g.
"""

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import LeafSystem

from bfc_drake.math.compiled_kernels import (
    difference,
    passivity_actuation,
    passivity_torques,
    reference_velocity_update,
)
from bfc_drake.plant.kinematics import RobotKinematics
from bfc_drake.robot.record import ContactSpec
from bfc_drake.systems.event_log import SystemEventLog
from bfc_drake.systems.hinge_contact import friction_limited_wrenches, hinge_blend


class PassivityTorqueController(LeafSystem):
    """Joint torques from reference accelerations and measured wrenches."""

    def __init__(self, controller_plant, contacts: Sequence[ContactSpec], base_body: str, period,
                 passivity_lambda, use_measured_wrenches=True, reset_base_reference=True,
                 reference_leak=0.0, hinge_friction=None):
        """`contacts`: the robot's `ContactSpec`s of the contacts, in order; `base_body`: its
        floating base. `hinge_friction`: None, or (μ_s, the faces' (h_x, h_y, μ), and the
        blend's load_high, load_low, edge_low, edge_high) of the hinge contacts' friction
        limit (`hinge_contact.friction_limited_wrenches`), with a `measured_wrenches` input."""
        super().__init__()
        self._kin = RobotKinematics.shared(controller_plant, contacts, base_body)
        self._B = controller_plant.MakeActuationMatrix()  # nv × nu, a selection
        self._lambda = passivity_lambda
        self._use_wrenches = use_measured_wrenches
        self._period = period
        self._reset_base = reset_base_reference
        base = self._kin.base_v if reset_base_reference else slice(0, 0)
        self._base_start, self._base_stop = base.start, base.stop  # the reset's v range
        self._leak = reference_leak
        self._n = len(contacts)
        nx = controller_plant.num_multibody_states()
        self._nq = controller_plant.num_positions()
        nv = controller_plant.num_velocities()
        self._zero_v = np.zeros(nv)
        self._u_max = np.array([
            controller_plant.get_joint_actuator(i).effort_limit()
            for i in controller_plant.GetJointActuatorIndices()
        ])
        self._log = SystemEventLog(self, "PassivityTorque")
        self._state_in = self.DeclareVectorInputPort("estimated_state", nx)
        self._accel_in = self.DeclareVectorInputPort("reference_acceleration", nv)
        self._wrench_in = self.DeclareVectorInputPort("contact_wrenches", 6 * self._n)
        self._hinge = hinge_friction
        if hinge_friction is not None:
            self._measured_in = self.DeclareVectorInputPort("measured_wrenches", 6 * self._n)
        self._alpha_r = self.DeclareDiscreteState(nv)
        self.DeclareInitializationDiscreteUpdateEvent(self._init_reference)
        # Unrestricted, as the plant's own step: it runs in the same phase, from the
        # same context, so the outputs it reads are the ones the plant step used.
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period, 0.0, lambda context, state: self._integrate(context, state.get_mutable_discrete_state()))
        self.DeclareVectorOutputPort(
            "actuation", self._B.shape[1], self._calc,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "reference_velocity_error", nv, self._calc_velocity_error,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket()},
        )

    def events(self, context) -> list[dict]:
        """The run's events (NaN guards) in `context` (this system's)."""
        return self._log.events(context)

    # α_r is the system's one discrete-state group, so `get_discrete_state_vector()` reads
    # it: one framework call, where `get_discrete_state(index)` takes two.

    def _calc_velocity_error(self, context, output):
        x = self._state_in.Eval(context)
        output.SetFromVector(difference(context.get_discrete_state_vector().value(), x[self._nq:]))

    def _init_reference(self, context, discrete_state):
        x = self._state_in.Eval(context)
        discrete_state.set_value(self._alpha_r, x[self._nq:])

    def _integrate(self, context, discrete_state):
        # α_r += T α̇_r, or α_r ← α when α̇_r is not finite. A leaky integral
        # (reference_leak > 0) relaxes α_r toward α, bounding what an unreachable
        # reference (a contact held by stiction) can wind up; the base is unactuated, so
        # its reference velocity follows the measurement.
        a_dot = self._accel_in.Eval(context)
        x = self._state_in.Eval(context)
        discrete_state.set_value(reference_velocity_update(
            context.get_discrete_state_vector().value(), a_dot, self._period, self._leak, x[self._nq:],
            self._base_start, self._base_stop))

    def _dynamics_terms(self, x, wrenches) -> tuple:
        """(M, C v, τ_g, Jᵀ F, Ṁ, v) at the state x, from the shared kinematics (its memo:
        the estimator's and the QP's terms of the same state)."""
        kin = self._kin
        kin.set_state(x)
        M, Cv, tau_g = kin.dynamics()
        F = kin.generalized_contact_forces(wrenches) if self._use_wrenches else self._zero_v
        return M, Cv, tau_g, F, kin.mass_matrix_derivative(), x[self._nq:]

    def torques(self, x, a_dot_r, alpha_r, wrenches):
        """The module docstring's τ, before saturation (`compiled_kernels.passivity_torques`)."""
        M, Cv, tau_g, F, Mdot, v = self._dynamics_terms(x, wrenches)
        return passivity_torques(M, Cv, tau_g, F, Mdot, v, a_dot_r, alpha_r - v, self._lambda, self._B)

    def _friction_limited(self, wrenches, measured):
        """`wrenches` with the hinge contacts' tangential forces in the cone of their
        measured loads (unchanged where the measurement is not finite)."""
        if not np.all(np.isfinite(measured)):
            return wrenches
        mu_s, limits, *thresholds = self._hinge
        blend, _, _ = hinge_blend(measured, limits, *thresholds)
        return friction_limited_wrenches(wrenches, measured, blend, mu_s)

    def _calc(self, context, output):
        x = self._state_in.Eval(context)
        a_dot = self._accel_in.Eval(context)
        wr = self._wrench_in.Eval(context)
        if self._hinge is not None:
            wr = self._friction_limited(wr, self._measured_in.Eval(context))
        a_r = context.get_discrete_state_vector().value()
        # `torques` and its saturation in one kernel call (`compiled_kernels.passivity_actuation`).
        u, finite = passivity_actuation(*self._dynamics_terms(x, wr), a_dot, a_r, self._lambda, self._B,
                                        self._u_max)
        if not finite:
            self._log.record(context, "nan_guard", "non-finite torque; output 0")
        output.SetFromVector(u)
