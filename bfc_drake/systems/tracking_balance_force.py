"""`TrackingBalanceForceController`: the paper's BFC along a moving reference (§VI).

§VI: "more dynamic cases require an adaptation through a linearization around a
time-dependent reference trajectory, using the same architecture". The architecture is
the paper's (eqs. 15–22); what moves is the point of the linearization:

    y^Δ(t) = (I − W) (x − x*(t)) + W (z − z*(t)),    u = u*(t) − K(t) y^Δ(t),

x*(t), u*(t) and the reference wrenches (z*(t) by eq. 15) from the reduced model's
equilibria along the CoM path with the feed-forward acceleration
(`bfc.motion.reference`), K(t) the LQR gains of eq. (22) designed at the static
equilibria along it and interpolated (`tvlqr.scheduled_gains`; chosen over the
time-varying LQR in docs/results/moving_references.md, "Moving references"). At build time this system
designs the static BFC at the initial posture (as `BalanceForceController`), the
reference around that design's believed model, checks the reference's wrenches against
every contact's limits (`check_feasibility`: a path no contact can carry is refused,
naming its keyframe) and tabulates it (`bfc.motion.table`, `table`). Per tick it
reads x*(t), u*(t), the reference wrenches and K(t) from its inputs, which the
`MotionReferenceSource` built on the same table provides: u is a function of the
inputs alone. Before the path and after it, the reference is the static equilibrium
and the output the paper's.

With contact events (a `ContactSchedule`, `bfc.motion.contact_schedule`) the reference
carries the schedule's prescribed wrenches and free contacts' rises and descents, and the
gains are `transition_gains.TransitionGains`: designs on the contacts in the reduced model
at each time, blended across each switch, with the free-contact task's rows for the
contacts out of it (their rows of u track their reference poses).

Inputs (beyond `BalanceForceController`'s): reference_state, reference_contact_accelerations,
reference_wrenches, reference_gain (`systems.motion_reference_source`).
"""

import time

import numpy as np

from bfc_drake.bfc.errors import EquilibriumError, InfeasibleWrenchError
from bfc_drake.bfc.motion.feasibility import check_feasibility
from bfc_drake.bfc.motion.reference import InfeasibleMotionError, MotionReference
from bfc_drake.bfc.motion.table import ReferenceTable
from bfc_drake.bfc.motion.transition_gains import FREE_CONTACT_FREQUENCY, TransitionGains
from bfc_drake.bfc.motion.tvlqr import BlendedLqrWeights, scheduled_gains
from bfc_drake.design_cache import cached
from bfc_drake.math.compiled_kernels import all_finite
from bfc_drake.math.compiled_kernels import blended_error as compiled_blended_error
from bfc_drake.systems.balance_force import BalanceForceController

# s: the reference's deflections are integrated with RK4 at this step (`MotionReference`'s
# integration_step): a bounded number of splits (the min_friction split is an LP). The
# split's dependence on the contacts' poses makes the lag stiff: at 5 ms RK4 diverged on
# scenario (d) (a 14 mm residual after the path), at 1 ms it ends 2e-12 from the final
# equilibrium (docs/results/scenario_d.md, "Scenario (d)").
REFERENCE_INTEGRATION_STEP = 0.001
REFERENCE_INPUTS = ("reference_state", "reference_contact_accelerations", "reference_wrenches",
                    "reference_gain")


def reference_input_sizes(n: int) -> dict[str, int]:
    """The sizes of the reference inputs for n contacts."""
    return {"reference_state": 18 + 18 * n, "reference_contact_accelerations": 6 * n,
            "reference_wrenches": 6 * n, "reference_gain": 6 * n * (12 + 12 * n)}


def _motion_design(gains, split_weights, path, split, split_cop_margin, split_min_normal_force, schedule,
                   gain_fraction_step, gain_time_step, free_contact_frequency, table_step, split_load=None):
    """(reference, its gains K(t), their table) about the static design `gains`: x*(t) and u*(t)
    along `path` (`MotionReference`), checked against every contact's limits, K(t)
    (`scheduled_gains`, or `TransitionGains` with contact events) and `ReferenceTable`."""
    try:
        reference = MotionReference.from_gains(
            gains, path, split=split, cop_margin=split_cop_margin, min_normal_force=split_min_normal_force,
            wrench_weights=split_weights, integration_step=REFERENCE_INTEGRATION_STEP, schedule=schedule,
            split_frames="deflected" if schedule is None else "rest", load_weighting=split_load)
        check_feasibility(reference).raise_if_infeasible()
        weights = BlendedLqrWeights.from_gains(gains)
        if schedule is None:
            gain_schedule = scheduled_gains(reference, weights, gain_fraction_step)
        else:
            gain_schedule = TransitionGains(reference, weights, gain_time_step, free_contact_frequency)
    except (EquilibriumError, InfeasibleWrenchError) as e:
        # No equilibrium at a point of the path (the static design there): the motion's fault.
        exc = InfeasibleMotionError(f"the reference along the motion has no equilibrium: {e}")
        exc.keyframes = []
        raise exc from None
    return reference, gain_schedule, ReferenceTable(reference, gain_schedule, table_step)


class TrackingBalanceForceController(BalanceForceController):
    """u = u*(t) − K(t) y^Δ(t) about the moving reference (module docstring)."""

    EVENT_SOURCE = "TrackingBalanceForceController"

    def __init__(self, controller_plant, contacts, base_body, q0, contact_stiffness, contact_friction,
                 model_error, config, path, gain_fraction_step: float = 0.1, table_step: float = 0.005,
                 base_rpy_bias_deg=(0.0, 0.0, 0.0), split: str = "least_norm",
                 split_cop_margin: float = 0.0, split_min_normal_force: float = 0.0,
                 split_weights=None, schedule=None, free_contact_frequency: float = FREE_CONTACT_FREQUENCY,
                 gain_time_step: float = 0.05, split_load=None):
        """`path`: the CoM's `CoMKeyframePath` (`config.motion.motion_path`); `schedule`: a
        `ContactSchedule` or None; the rest as `BalanceForceController`'s and the scenario's
        `motion` block."""
        free = ({} if schedule is None else
                {contacts[i].name: h for i, h in schedule.initially_free.items()})
        super().__init__(controller_plant, contacts, base_body, q0, contact_stiffness, contact_friction,
                         model_error, config, base_rpy_bias_deg, split, split_cop_margin,
                         split_min_normal_force, split_weights, free_contacts=free, split_load=split_load)
        t0 = time.perf_counter()
        # The reference, its gains and its table depend on these alone (and the package's
        # code): built once, then loaded from the design cache.
        inputs = (self.gains.design_values(), path, split, split_cop_margin, split_min_normal_force,
                  self.split_weights, schedule, gain_fraction_step, gain_time_step, free_contact_frequency,
                  table_step, REFERENCE_INTEGRATION_STEP)
        if self.split_load is not None:  # (inactive: the key of the least-norm split, as before)
            inputs = (*inputs, self.split_load)
        self.reference, self.gain_schedule, self.table = cached(
            "motion_reference", inputs,
            lambda: _motion_design(self.gains, self.split_weights, path, split, split_cop_margin,
                                   split_min_normal_force, schedule, gain_fraction_step, gain_time_step,
                                   free_contact_frequency, table_step, self.split_load))
        self.motion_build_time_s = time.perf_counter() - t0
        n = self._n
        sizes = reference_input_sizes(n)
        self._ref_in = {name: self.DeclareVectorInputPort(name, sizes[name]) for name in REFERENCE_INPUTS}
        self._ny = 12 + 12 * n
        m = self.gains.model
        self._K_fp_inv, self._K_tp_inv = m.K_fp_inv, m.K_tp_inv

    def _reference_arguments(self, context) -> tuple:
        """x*(t) and z*(t) as `compiled_kernels.blended_error` takes them, from the inputs."""
        n = self._n
        x = self._ref_in["reference_state"].Eval(context)
        per = x[18:].reshape(n, 18)
        R_cb = per[:, 3:12].reshape(n, 3, 3)
        w = self._ref_in["reference_wrenches"].Eval(context).reshape(n, 6)
        zf = -(R_cb @ (self._K_fp_inv @ w[:, :3, None]))[..., 0]
        zt = -(R_cb @ (self._K_tp_inv @ w[:, 3:, None]))[..., 0]
        W, z_index = self._blend_args[12], self._blend_args[13]
        c = np.ascontiguousarray
        return (c(x[0:3]), c(x[3:6]), c(x[6:15].reshape(3, 3).T), c(x[15:18]), c(per[:, 0:3]),
                c(np.swapaxes(R_cb, 1, 2)), c(per[:, 12:15]), c(per[:, 15:18]), self._K_fp_inv,
                self._K_tp_inv, c(zf), c(zt), W, z_index)

    def _tracking_error(self, context, wrenches) -> np.ndarray:
        return compiled_blended_error(self._com_in.Eval(context), self._contacts_in.Eval(context), wrenches,
                                      *self._reference_arguments(context))

    def _calc_y(self, context, output):
        output.SetFromVector(self._tracking_error(context, self._wrench_in.Eval(context)))

    def _calc_u(self, context, output):
        wr = self._wrench_in.Eval(context)
        if not np.count_nonzero(wr):
            # Before the first plant step the reaction port reads zero: the reference's wrenches.
            y = self._tracking_error(context, self._ref_in["reference_wrenches"].Eval(context))
        else:
            y = self._y_port.Eval(context)
        u_star = self._ref_in["reference_contact_accelerations"].Eval(context)
        K = self._ref_in["reference_gain"].Eval(context).reshape(6 * self._n, self._ny)
        u = u_star - K @ y
        if not all_finite(u):
            self._log.record(context, "nan_guard", "non-finite u; output u*(t)")
            u = np.array(u_star)
        output.SetFromVector(u)
