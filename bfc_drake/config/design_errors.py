"""The scenario fields a failure at build time comes from (`design_error_fields`).

A controller design that fails (the LQR's weights not positive semi-definite, a
singular blend, no static equilibrium or no feasible reference wrenches) or an
initial posture the inverse kinematics cannot find is bad input: `simulate.run`
raises it as an `errors.DesignError` naming these fields, before anything is written.
"""

from bfc_drake.config.errors import INITIAL_POSTURE_FIELDS
from bfc_drake.config.schema import ConstrainedBalanceForceConfig, HorizonBalanceForceConfig


def design_error_fields(exc: Exception, stabilizer=None, motion=None) -> list[str] | None:
    """The scenario fields a controller design failure comes from; None if it is not one.

    `motion`: the scenario's `motion:` block; a reference that breaks a contact limit
    (`InfeasibleMotionError`) names the keyframes the path was heading to."""
    from bfc_drake.bfc.motion.reference import InfeasibleMotionError  # noqa: PLC0415 - numpy/scipy only
    from bfc_drake.config.motion import keyframe_field  # noqa: PLC0415

    if isinstance(exc, InfeasibleMotionError):
        names = getattr(exc, "keyframes", [])
        fields = list(dict.fromkeys(keyframe_field(motion, k) for k in names)) if motion is not None else []
        return fields or ["motion.keyframes"]
    fields = _design_error_fields(exc)
    nested = (ConstrainedBalanceForceConfig, HorizonBalanceForceConfig)
    if fields is not None and isinstance(stabilizer, nested):
        # The constrained and the MPC BFC's LQR fields live in their `bfc` block.
        return [f.replace("stabilizer.", "stabilizer.bfc.", 1) for f in fields]
    return fields


def _design_error_fields(exc: Exception) -> list[str] | None:
    from bfc_drake.bfc.errors import (  # noqa: PLC0415 - numpy/scipy only
        EquilibriumError,
        InfeasibleWrenchError,
        SingularBlendError,
    )
    from bfc_drake.math.lqr import LqrError, WeightMatrixError  # noqa: PLC0415

    if isinstance(exc, WeightMatrixError):
        if str(exc).startswith("P"):
            return ["stabilizer.p_contact"]
        return ["stabilizer.q_com", "stabilizer.q_contact"]
    if isinstance(exc, SingularBlendError):
        return ["stabilizer.w_f", "stabilizer.w_t"]
    if isinstance(exc, LqrError):
        return ["stabilizer.q_com", "stabilizer.q_contact", "stabilizer.p_contact"]
    from bfc_drake.robot.posture import InitialPostureError  # noqa: PLC0415 - needs Drake

    if isinstance(exc, EquilibriumError | InfeasibleWrenchError):
        return ["initial.com", "contacts[*].position", "contacts[*].friction"]
    if isinstance(exc, InitialPostureError):
        return list(INITIAL_POSTURE_FIELDS)
    return None  # not a design failure: an internal error
