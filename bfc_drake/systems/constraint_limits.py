"""What the constrained and the MPC BFC share: their contacts' wrench limits, and the BFC's
reference designed again inside them (`bfc.constrained.reference_inside_limits`)."""

from collections.abc import Sequence

from bfc_drake.bfc.constrained import WrenchLimits, reference_inside_limits
from bfc_drake.bfc.errors import InfeasibleWrenchError
from bfc_drake.bfc.friction_split import UnboundedSqueezeError
from bfc_drake.robot.record import ContactSpec


def contact_wrench_limits(contacts: Sequence[ContactSpec], contact_friction: dict,
                          config) -> tuple[WrenchLimits, ...]:
    """One `WrenchLimits` a contact, from a config with friction_margin, min_normal_force,
    cop_margin and friction_facets (the sole's or palm's size from its `ContactSpec`)."""
    return tuple(
        WrenchLimits(mu=float(contact_friction[c.name]), half_size=c.half_size,
                     friction_margin=config.friction_margin, min_normal_force=config.min_normal_force,
                     cop_margin=config.cop_margin, facets=config.friction_facets)
        for c in contacts)


def redesign_inside_limits(controller, bfc) -> None:
    """Set `controller.gains` to x*, A, B, M, N, K (eqs. 14–22) from a reference inside
    `controller.limits`, split as the controller's; if none exists, keep the paper's and
    log a "reference_outside_constraints" event at build time."""
    try:
        controller.gains = reference_inside_limits(controller.gains, controller.limits, bfc.q_com,
                                                   bfc.q_contact, bfc.p_contact, bfc.w_f, bfc.w_t,
                                                   controller._split)
    except (InfeasibleWrenchError, UnboundedSqueezeError) as e:
        controller._log.record_at_build(0.0, "reference_outside_constraints",
                                        f"no reference distribution inside the constraints ({e}); "
                                        "the paper's kept")
