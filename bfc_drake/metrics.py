"""Run logs and metrics (design.md "Run outputs").

Contact quantities come from the noiseless F/T readings, in each contact frame:
CoP = (−τ_y/f_z, τ_x/f_z), margin = distance from the CoP to the nearest edge of the
sole or palm (negative outside), friction ratio = ‖f_xy‖/f_z.
"""

import json
from pathlib import Path

import numpy as np

from bfc_drake.robot import CONTACTS

LOG_DOC = {
    "t": "sample times (s)",
    "com": "CoM position, world (m), from the estimator",
    "com_velocity": "CoM velocity, world (m/s)",
    "com_reference": "the reference CoM (initial), world (m)",
    "com_error": "CoM position minus reference (m)",
    "base_rotation": "base orientation (rows of R), as estimated",
    "q": "plant positions of the robot",
    "v": "plant velocities of the robot",
    "tau": "joint torques commanded",
    "wrench_true": "per contact (f, τ) in the contact frame, noiseless (N, N·m)",
    "wrench_measured": "the same with sensor noise",
    "cop": "per contact CoP (x, y) in the contact frame (m)",
    "friction_ratio": "per contact ‖f_xy‖/f_z",
    "u": "stabilizer output: desired contact accelerations in the CoM frame",
    "push_force": "total external push force, world (N)",
    "alpha_r_error": "α_r − α, the passivity layer's reference velocity error (eq. 24)",
    "contact_names": "the contacts, in the order of the per-contact arrays",
}
# Present only for some stabilizers.
LOG_DOC_OPTIONAL = {
    "qp_wrenches": "baseline: the contact wrenches of the contact-force QP, (f, τ) per contact",
    "stabilizer_log_y_delta": "BFC: y^Δ = (I − W) x^Δ + W z^Δ (eq. 16)",
    "stabilizer_log_zmp": "baseline: measured and desired ZMP, world (m)",
    "stabilizer_log_dcm_error": "baseline: DCM error ξ_ref − ξ, world (m)",
    "stabilizer_log_constraint_qp": "constrained BFC: QP status (0 inactive, 1 active, 2 relaxed, −1 "
    "infeasible → u_LQR, −2 NaN guard), max |u − u_LQR|, daqp iterations",
}


def collect_log(handles, context) -> dict:
    """Time series from the diagram's loggers, as plain arrays."""
    data = handles.logger.data
    t = handles.logger.times()
    com_state = data("com_state")
    nq = handles.plant.num_positions(handles.robot)
    x = data("plant_state")
    n = len(handles.contact_names)
    wt = data("true_wrenches").reshape(-1, n, 6)
    wm = data("measured_wrenches").reshape(-1, n, 6)
    fz = wt[:, :, 2]
    safe = np.where(np.abs(fz) > 1e-6, fz, np.nan)
    cop = np.stack([-wt[:, :, 4] / safe, wt[:, :, 3] / safe], axis=-1)
    ratio = np.hypot(wt[:, :, 0], wt[:, :, 1]) / safe
    ref = np.asarray(handles.info["initial_com"])
    log = {
        "t": t,
        "com": com_state[:, 0:3],
        "com_velocity": com_state[:, 3:6],
        "com_reference": np.tile(ref, (len(t), 1)),
        "com_error": com_state[:, 0:3] - ref,
        "base_rotation": com_state[:, 6:15],
        "q": x[:, :nq],
        "v": x[:, nq:],
        "tau": data("actuation"),
        "wrench_true": wt,
        "wrench_measured": wm,
        "cop": cop,
        "friction_ratio": ratio,
        "u": data("desired_contact_accelerations"),
        "alpha_r_error": data("reference_velocity_error"),
        "push_force": data("push_force"),
        "contact_names": np.array(handles.contact_names),
    }
    for name in handles.logger._samples:
        if name.startswith("stabilizer_") or name == "qp_wrenches":
            log[name] = data(name).reshape(len(t), -1) if name == "qp_wrenches" else data(name)
    return log


def settling_time(t, err, band, after):
    """First time after `after` from which |err| stays inside `band`; None if never."""
    mask = t >= after
    if not np.any(mask):
        return None
    tt, ee = t[mask], np.abs(err[mask])
    outside = np.flatnonzero(ee > band)
    if len(outside) == 0:
        return float(tt[0])
    if outside[-1] == len(tt) - 1:
        return None
    return float(tt[outside[-1] + 1])


def compute_metrics(scenario, handles, log, fell, fall_time, fall_reason, completed, wall_time,
                    build_time, events, controller, sim_time) -> dict:
    t = log["t"]
    duration = float(sim_time)
    err = np.linalg.norm(log["com_error"], axis=1) if len(t) else np.zeros(0)
    contacts = {}
    for k, name in enumerate(handles.contact_names):
        hx, hy = CONTACTS[name].half_size
        cop = log["cop"][:, k]
        fz = log["wrench_true"][:, k, 2]
        valid = (t > 2 * scenario.time_step) & np.isfinite(cop[:, 0])
        c = cop[valid] if np.any(valid) else np.zeros((1, 2))
        margin = np.minimum(hx - np.abs(c[:, 0]), hy - np.abs(c[:, 1]))
        ratio = log["friction_ratio"][valid, k] if np.any(valid) else np.zeros(1)
        contacts[name] = {
            "cop_max_abs_m": np.nanmax(np.abs(c), axis=0).tolist(),
            "cop_margin_min_m": float(np.nanmin(margin)),
            "friction_ratio_max": float(np.nanmax(ratio)),
            "normal_force_min_n": float(np.min(fz[t > 2 * scenario.time_step]))
            if np.any(t > 2 * scenario.time_step) else 0.0,
            "lost_contact": bool(np.any(fz[t > 2 * scenario.time_step] < 1.0)),
        }
    push_end = max((p.start + p.duration for p in scenario.pushes), default=0.0)
    ex = log["com_error"][:, 0] if len(t) else np.zeros(0)
    metrics = {
        "scenario": scenario.name,
        "controller": controller,
        "duration_s": duration,
        "completed": bool(completed and not fell and duration >= scenario.duration - 1e-6),
        "fell": bool(fell),
        "fall_time_s": fall_time if fell else None,
        "fall_reason": fall_reason,
        "com_error_max_m": float(err.max()) if len(err) else None,
        "com_error_final_m": float(err[-1]) if len(err) else None,
        "com_error_x_max_m": float(np.abs(ex).max()) if len(ex) else None,
        "com_settling_time_s": settling_time(t, err, 0.005, push_end) if scenario.pushes else None,
        "contacts": contacts,
        "wall_time_s": wall_time,
        "build_time_s": build_time,
        # The BFC's gains (equilibrium, A, B, M, N, LQR) are computed once, at build time.
        "stabilizer_build_time_s": getattr(handles.stabilizer, "build_time_s", None),
        # The constrained BFC's QP counters (ticks, qp_active, qp_relaxed, qp_fallbacks, nan_guards).
        "stabilizer_stats": dict(getattr(handles.stabilizer, "stats", {})) or None,
        "realtime_factor": duration / wall_time if wall_time > 0 else None,
        "events": events[:200],
        "num_events": len(events),
        "contact_stiffness": handles.info.get("contact_stiffness"),
    }
    return metrics


def write_outputs(out: Path, metrics: dict, log: dict) -> None:
    out = Path(out)
    (out / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2))
    np.savez_compressed(out / "log.npz", **log)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, float | np.floating):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x
