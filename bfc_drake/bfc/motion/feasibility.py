"""Whether a moving reference's contact wrenches stay inside each contact's limits (§VI).

The BFC alone does not keep the contacts' limits; the reference must. ``check_feasibility``
checks each sample of a ``MotionReference`` (``bfc.motion.reference``): f_z ≥ f_min, the CoP
in the sole, the friction cone, the yaw torque, in the frames the split kept them in; it
names the sample, the contact and the keyframe (or the contact event) that fail.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bfc_drake.bfc.motion.reference import InfeasibleMotionError, MotionReference

__all__ = ["FeasibilityViolation", "FeasibilityReport", "check_feasibility"]


@dataclass(frozen=True)
class FeasibilityViolation:
    """One contact limit broken at one sample: `kind` is normal_force (f_z vs f_min), cop_x,
    cop_y (|CoP| vs the sole's half size, m), friction (‖f_t‖/f_z vs μ) or yaw (|t_z|/f_z vs
    torsion_mu); `keyframe` the name of the keyframe the path is heading to."""

    sample: int
    time: float
    contact: str
    kind: str
    value: float
    limit: float
    keyframe: str

    def __str__(self) -> str:
        return (f"t = {self.time:.3f} s (sample {self.sample}, toward {self.keyframe!r}): contact "
                f"{self.contact}: {self.kind} {self.value:.4g} beyond the limit {self.limit:.4g}")


@dataclass(frozen=True)
class FeasibilityReport:
    """The samples checked and every violation, in time order."""

    times: np.ndarray
    violations: tuple[FeasibilityViolation, ...]

    @property
    def feasible(self) -> bool:
        return not self.violations

    @property
    def first(self) -> FeasibilityViolation | None:
        return self.violations[0] if self.violations else None

    def failing_contacts(self) -> list[str]:
        return sorted({v.contact for v in self.violations})

    def failing_keyframes(self) -> list[str]:
        return list(dict.fromkeys(v.keyframe for v in self.violations))

    def raise_if_infeasible(self) -> None:
        if self.violations:
            more = f" (and {len(self.violations) - 1} more)" if len(self.violations) > 1 else ""
            exc = InfeasibleMotionError(f"the motion breaks a contact limit: {self.first}{more}; "
                                        f"keyframes {self.failing_keyframes()}")
            exc.keyframes = self.failing_keyframes()
            raise exc


def check_feasibility(reference: MotionReference, times: Sequence[float] | None = None, *,
                      sample_step: float = 0.01, min_normal_force=None, half_sizes=None, mu=None,
                      tolerance: float = 1e-6) -> FeasibilityReport:
    """Check each sample's contact wrenches against the contacts' limits (§VI: the BFC alone
    does not keep them; the reference must).

    Limits per contact: f_z ≥ f_min, |t_y|/f_z ≤ X and |t_x|/f_z ≤ Y (the CoP in the
    (X, Y) half-size rectangle), ‖f_t‖ ≤ μ f_z (the cone, not the split's pyramid), |t_z| ≤
    torsion_mu f_z. Defaults from the model's ``ReducedContact`` (f_min, half_size, mu);
    `min_normal_force`, `half_sizes` ((n, 2)) and `mu` override them. `times` default to
    the reference's span every `sample_step` s. CoP, friction and yaw are not checked where
    f_z ≤ 0 (the normal force is then the violation).
    """
    contacts = reference.model.contacts
    n = len(contacts)
    if times is None:
        steps = max(1, int(math.ceil((reference.end_time - reference.start_time) / sample_step)))
        times = np.linspace(reference.start_time, reference.end_time, steps + 1)
    times = np.asarray(times, float)
    f_min = (np.array([c.f_min for c in contacts]) if min_normal_force is None
             else np.broadcast_to(np.asarray(min_normal_force, float), (n,)))
    hs = (np.array([c.half_size for c in contacts], float) if half_sizes is None
          else np.broadcast_to(np.asarray(half_sizes, float), (n, 2)))
    mus = (np.array([c.mu for c in contacts]) if mu is None else np.broadcast_to(np.asarray(mu, float), (n,)))
    scale = reference.model.mass * float(np.linalg.norm(reference.model.gravity))
    out = []
    schedule = reference.schedule
    for k, t in enumerate(times):
        wl, _, seg = reference.wrenches_at(t)
        if reference.split_frames == "rest":
            # The limits in the frames the split kept them in (the rest frames).
            rot = reference.contact_poses(reference.deflection(t), t)[1]
            to_rest = np.swapaxes(reference.model.rest_rotations, 1, 2) @ rot
            wl = np.concatenate([np.einsum("nij,nj->ni", to_rest, wl[:, :3]),
                                 np.einsum("nij,nj->ni", to_rest, wl[:, 3:])], axis=1)
        label = reference.path.segment_label(seg)
        phases = None if schedule is None else schedule.phases(t)
        if phases is not None:
            events = [ph.event for ph in phases if ph.event and ph.mode not in ("loaded", "free")]
            if events:
                label = f"{label}; contact event {events[0]!r}"
        for i, c in enumerate(contacts):
            if phases is not None and not phases[i].in_model:
                continue  # a free contact exerts nothing
            f, tq = wl[i, :3], wl[i, 3:]
            fz = float(f[2])
            if phases is not None and phases[i].prescribed:
                pass  # its normal force is the schedule's ramp, below f_min at its ends
            elif fz < f_min[i] - tolerance * scale:
                out.append(FeasibilityViolation(k, float(t), c.name, "normal_force", fz, float(f_min[i]),
                                                label))
            if fz <= 0.0:
                continue
            for kind, value, limit in (
                ("cop_x", abs(tq[1]) / fz, hs[i, 0]),
                ("cop_y", abs(tq[0]) / fz, hs[i, 1]),
                ("friction", float(np.hypot(f[0], f[1])) / fz, mus[i]),
                ("yaw", abs(tq[2]) / fz, c.torsion_mu),
            ):
                if value > limit * (1.0 + tolerance) + tolerance * 1e-3:
                    out.append(FeasibilityViolation(k, float(t), c.name, kind, float(value), float(limit),
                                                    label))
    return FeasibilityReport(times, tuple(out))
