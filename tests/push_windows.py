"""Closed-loop checks outside a scenario's push: the push and the settling after it are
excluded, as the motion scenarios' targets ask ("outside the push")."""

from __future__ import annotations

import numpy as np

from bfc_drake.loop.metrics import LOADED_FORCE


def outside(log, start: float, end: float) -> np.ndarray:
    """The samples before `start` or after `end` (s)."""
    t = log["t"]
    return (t < start) | (t > end)


def friction_ratio_max_outside(log, start: float, end: float) -> dict[str, float]:
    """Each contact's largest friction ratio ‖f_t‖/f_z outside [start, end], counted as the
    run's metrics count it: while the contact is in the reduced model and loaded (≥ 1 N)."""
    keep = outside(log, start, end)
    names = [str(n) for n in log["contact_names"]]
    active = np.asarray(log["active_contacts"]) >= 1.0 - 1e-9
    loaded = log["wrench_true"][:, :, 2] >= LOADED_FORCE
    ratio = log["friction_ratio"]
    return {n: float(np.nanmax(np.where(keep & active[:, k] & loaded[:, k], ratio[:, k], 0.0)))
            for k, n in enumerate(names)}
