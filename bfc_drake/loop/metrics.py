"""Run logs and metrics (docs/run_outputs.md).

Contact quantities come from the noiseless F/T readings, in each contact frame:
CoP = (−τ_y/f_z, τ_x/f_z), margin = distance from the CoP to the nearest edge of the
sole or palm (negative outside), friction ratio = ‖f_xy‖/f_z.
"""

import json
import os
from pathlib import Path

import numpy as np

from bfc_drake.bfc.errors import InfeasibleWrenchError
from bfc_drake.bfc.friction_split import (
    SplitContact,
    SplitSolverError,
    UnboundedSqueezeError,
    friction_utilization,
    min_friction_utilization,
)
from bfc_drake.bfc.internal_forces import INTERNAL_WRENCH_LENGTH, grasp_matrix, internal_wrenches
from bfc_drake.plant.slip import tangential_slip

LOADED_FORCE = 1.0  # N: below this normal force a contact is lost
EXCESS_FRICTION_PERIOD = 0.01  # s: the friction split is solved at the log's samples this far apart
SLIDE_FRACTION = 0.99  # a loaded contact whose friction ratio reaches 0.99 μ slides

LOG_DOC = {
    "t": "sample times (s)",
    "com": "CoM position, world (m), from the estimator",
    "com_velocity": "CoM velocity, world (m/s)",
    "com_reference": "the reference CoM (initial, or the motion's p(t)), world (m)",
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
    "slip": "per contact, the contact frame origin's displacement from its initial point in the "
            "support's plane (support x, y), from the plant's true state (m)",
    "slip_velocity": "per contact, the tangential speed of the contact frame origin (m/s)",
    "internal_wrench": "per contact, the internal part (I − G⁺G)·F of the noiseless wrenches, "
                       "torques weighed as τ/ℓ, ℓ = 0.1 m (bfc_drake.bfc.internal_forces), (N, N·m)",
    "internal_force": "the norm of the stacked internal wrenches, (f, τ/ℓ) (N)",
    "friction_split_t": "the times, every EXCESS_FRICTION_PERIOD s, of the two arrays below (s)",
    "min_friction_utilization": "the least largest friction utilization of the noiseless net contact "
                                "wrench about the CoM (bfc_drake.bfc.friction_split, the contacts' full "
                                "faces, an 8-facet pyramid); NaN where a contact is unloaded",
    "excess_friction": "the noiseless wrenches' largest friction utilization minus that least one "
                       "(the internal force against the min_friction anchor); NaN where unloaded",
    "friction_split_failed": "at the times of friction_split_t, true where every contact was loaded but "
                             "the split's solver failed (bfc_drake.bfc.friction_split.SplitSolverError); "
                             "the two arrays above are NaN there",
    "contact_names": "the contacts, in the order of the per-contact arrays",
}
# With a `motion:` block (the moving reference's, `MotionReferenceSource`).
LOG_DOC_MOTION = {
    "static_normal_forces": "each contact's normal force of the split holding the CoM still at the "
    "reference p(t) (N)",
    "active_contacts": "each contact's weight in the reduced model: 1 in, 0 out (removed, free), "
    "between while its gains blend (contact events)",
    "reference_time": "the reference's time τ (s): t, or behind it while the reference waited for a "
    "detected touch-down",
}
# Present only for some stabilizers.
LOG_DOC_OPTIONAL = {
    "qp_wrenches": "baseline: the contact wrenches of the contact-force QP, (f, τ) per contact",
    "regulated_wrenches": "internal_forces.mode regulated: the wrenches eq. (2) used, (f, τ) per contact",
    "stabilizer_log_y_delta": "BFC: y^Δ = (I − W) x^Δ + W z^Δ (eq. 16)",
    "stabilizer_log_zmp": "baseline: measured and desired ZMP, world (m)",
    "stabilizer_log_dcm_error": "baseline: DCM error ξ_ref − ξ, world (m)",
    "stabilizer_log_constraint_qp": "constrained BFC: QP status (0 inactive, 1 active, 2 relaxed, −1 "
    "infeasible → u_LQR, −2 NaN guard), max |u − u_LQR|, daqp iterations",
    "stabilizer_log_mpc": "MPC BFC, the last plan's: status (0 inactive, 1 active, 2 relaxed, −1 solver "
    "failure → v = 0, −2 NaN guard), max |v| of its first node, largest slack (N), solver iterations, "
    "solves so far",
}


def collect_log(handles, context) -> dict:
    """Time series from the diagram's logger, as plain arrays (`context`: the diagram's)."""
    logger = handles.logger
    logger_context = logger.GetMyContextFromRoot(context)

    def data(name):
        return logger.data(logger_context, name)

    t = logger.times(logger_context)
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
    if "reference_com" in logger.names:
        ref = data("reference_com")  # the moving reference's p(t)
    else:
        ref = np.tile(np.asarray(handles.info["initial_com"]), (len(t), 1))
    p_W, R_W, v_W = contact_frame_trajectories(handles, x)
    R_WS = np.array([handles.contacts[name].X_WC.rotation().matrix() for name in handles.contact_names])
    slip, slip_speed = tangential_slip(p_W, v_W, R_WS)
    if len(t):
        w_int, f_int = internal_wrenches(wt, p_W, R_W)
    else:
        w_int, f_int = np.zeros_like(wt), np.zeros(0)
    split_t, u_min, excess, split_failed = friction_split_trace(handles, t, wt, p_W, R_W, com_state[:, 0:3])
    log = {
        "t": t,
        "com": com_state[:, 0:3],
        "com_velocity": com_state[:, 3:6],
        "com_reference": ref,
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
        "slip": slip,
        "slip_velocity": slip_speed,
        "internal_wrench": w_int,
        "internal_force": f_int,
        "friction_split_t": split_t,
        "min_friction_utilization": u_min,
        "excess_friction": excess,
        "friction_split_failed": split_failed,
        "contact_names": np.array(handles.contact_names),
    }
    for name in logger.names:
        if name.startswith("stabilizer_"):
            log[name] = data(name)
        elif name == "qp_wrenches":
            log[name] = data(name).reshape(len(t), -1)
        elif name == "regulated_wrenches":
            log[name] = data(name).reshape(len(t), n, 6)
        elif name in ("static_normal_forces", "active_contacts"):
            log[name] = data(name)
        elif name == "reference_time":
            log[name] = data(name).reshape(-1)
    return log


def friction_split_trace(handles, t, wrenches, positions, rotations, com, period=EXCESS_FRICTION_PERIOD):
    """(times, u*, excess, failed) at the samples of `t` `period` apart: u* the least
    largest friction utilization of the net wrench of `wrenches` (T, n, 6) about `com`
    (T, 3) (`friction_split.min_friction_utilization`: the contacts' full faces and
    friction, f_z ≥ 0, an 8-facet pyramid), excess their own largest utilization minus u*.
    NaN where a contact carries less than LOADED_FORCE or no split exists (a fall), and
    where the split's solver failed (`failed` true there): a metric's solver never costs
    the run its files."""
    if not len(t):
        return np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, bool)
    picks = [0]
    for k in range(1, len(t)):
        if t[k] - t[picks[-1]] >= period - 1e-9:
            picks.append(k)
    records = [handles.contacts[name] for name in handles.contact_names]
    mu = np.array([r.friction for r in records])
    u_min = np.full(len(picks), np.nan)
    excess = np.full(len(picks), np.nan)
    failed = np.zeros(len(picks), bool)
    for j, k in enumerate(picks):
        W = wrenches[k]
        if not np.all(np.isfinite(W)) or np.any(W[:, 2] < LOADED_FORCE):
            continue
        contacts = [SplitContact(positions[k, i], rotations[k, i], r.friction, r.half_size)
                    for i, r in enumerate(records)]
        net = grasp_matrix(positions[k], rotations[k], com[k]) @ W.reshape(-1)
        try:
            u_min[j] = min_friction_utilization(contacts, net, com[k])
        except (InfeasibleWrenchError, UnboundedSqueezeError, ValueError):
            continue
        except SplitSolverError:
            failed[j] = True
            continue
        excess[j] = float(friction_utilization(W, mu).max()) - u_min[j]
    return np.asarray(t)[picks], u_min, excess, failed


def _nanmax(a, axis=None):
    """np.nanmax, NaN (no warning) where every entry is NaN."""
    a = np.asarray(a, float)
    return np.where(np.all(np.isnan(a), axis=axis), np.nan,
                    np.nanmax(np.where(np.isnan(a), -np.inf, a), axis=axis))


def contact_frame_trajectories(handles, x: np.ndarray):
    """World position (T, n, 3), rotation (T, n, 3, 3) and origin velocity (T, n, 3) of each
    contact frame, from the robot's logged true state x = (q, v), in the controller plant
    (the same robot model; the frames are the station's `Contact.frame`)."""
    plant = handles.controller_plant
    ctx = plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(handles.contacts[name].frame) for name in handles.contact_names]
    T, n = len(x), len(frames)
    p = np.zeros((T, n, 3))
    R = np.zeros((T, n, 3, 3))
    v = np.zeros((T, n, 3))
    for k in range(T):
        plant.SetPositionsAndVelocities(ctx, x[k])
        for j, frame in enumerate(frames):
            X = frame.CalcPoseInWorld(ctx)
            p[k, j] = X.translation()
            R[k, j] = X.rotation().matrix()
            v[k, j] = frame.CalcSpatialVelocityInWorld(ctx).translational()
    return p, R, v


def _finite_max(a) -> float | None:
    """The largest finite entry of `a`; None if none (or no array)."""
    a = np.asarray([] if a is None else a, float)
    a = a[np.isfinite(a)]
    return float(a.max()) if len(a) else None


def _finite_last(a) -> float | None:
    """The last finite entry of `a`; None if none."""
    a = np.asarray([] if a is None else a, float)
    a = a[np.isfinite(a)]
    return float(a[-1]) if len(a) else None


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


def stabilizer_stats(handles, context) -> dict | None:
    """The stabilizer's per-run counters (the constrained BFC's `stats(context)`: ticks,
    qp_active, qp_relaxed, qp_fallbacks, nan_guards) in the diagram's `context`; None
    for the others, or without a context."""
    stabilizer = handles.stabilizer
    if context is None or not callable(getattr(stabilizer, "stats", None)):
        return None
    return stabilizer.stats(stabilizer.GetMyContextFromRoot(context)) or None


def compute_metrics(scenario, handles, log, fell, fall_time, fall_reason, completed, wall_time,
                    build_time, events, controller, sim_time, context=None) -> dict:
    """metrics.json's values; `context` (the diagram's, at the end of the run) gives the
    stabilizer's counters (`stabilizer_stats`). Each contact's face and friction are the
    station's records' (`handles.contacts`, `Contact.half_size` and `Contact.friction`)."""
    t = log["t"]
    duration = float(sim_time)
    err = np.linalg.norm(log["com_error"], axis=1) if len(t) else np.zeros(0)
    contacts = {}
    # With contact events a contact's CoP, friction and losses count while it is in the
    # reduced model (active 1), not while it is removed, lifted or switching.
    active = log.get("active_contacts")
    in_model = (np.ones((len(t), len(handles.contact_names)), bool) if active is None
                else np.asarray(active) >= 1.0 - 1e-9)
    for k, name in enumerate(handles.contact_names):
        record = handles.contacts[name]
        hx, hy = record.half_size
        cop = log["cop"][:, k]
        fz = log["wrench_true"][:, k, 2]
        valid = (t > 2 * scenario.time_step) & np.isfinite(cop[:, 0]) & in_model[:, k]
        # No sample after the first two steps (a fall at t = 0, a very coarse step):
        # the CoP statistics are unknown (null in metrics.json), not zero.
        c = cop[valid] if np.any(valid) else np.full((1, 2), np.nan)
        margin = np.minimum(hx - np.abs(c[:, 0]), hy - np.abs(c[:, 1]))
        ratio = log["friction_ratio"][valid, k] if np.any(valid) else np.full(1, np.nan)
        mu = record.friction
        loaded = valid & (fz >= LOADED_FORCE)
        slip = np.linalg.norm(log["slip"][:, k], axis=-1) if len(t) else np.zeros(1)
        contacts[name] = {
            "slip_max_m": float(slip.max()),
            "slip_final_m": float(slip[-1]),
            "slip_velocity_max_m_s": float(log["slip_velocity"][:, k].max()) if len(t) else 0.0,
            "cop_max_abs_m": _nanmax(np.abs(c), axis=0).tolist(),
            "cop_margin_min_m": float(-_nanmax(-margin)),
            "friction_ratio_max": float(_nanmax(ratio)),
            "normal_force_min_n": float(np.min(fz[(t > 2 * scenario.time_step) & in_model[:, k]]))
            if np.any((t > 2 * scenario.time_step) & in_model[:, k]) else None,
            "lost_contact": bool(np.any(fz[(t > 2 * scenario.time_step) & in_model[:, k]] < LOADED_FORCE)),
            "friction": mu,
            "slid": bool(np.any(log["friction_ratio"][loaded, k] >= SLIDE_FRACTION * mu)),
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
        # ‖(I − G⁺G) F‖ of the noiseless wrenches, torques as τ/ℓ (bfc_drake.bfc.internal_forces).
        "internal_force_max_n": float(log["internal_force"].max()) if len(t) else None,
        "internal_force_final_n": float(log["internal_force"][-1]) if len(t) else None,
        "internal_force_torque_length_m": INTERNAL_WRENCH_LENGTH,
        # Against the min_friction anchor (bfc_drake.bfc.friction_split), every 10 ms: the
        # wrenches' largest friction utilization minus the least their net wrench allows.
        "excess_friction_max": _finite_max(log.get("excess_friction")),
        "excess_friction_final": _finite_last(log.get("excess_friction")),
        "min_friction_utilization_max": _finite_max(log.get("min_friction_utilization")),
        "friction_split_failures": int(np.count_nonzero(log.get("friction_split_failed", []))),
        "friction_model": scenario.plant.friction_model,
        "stiction_tolerance_m_s": scenario.plant.resolved_stiction_tolerance(),
        "wall_time_s": wall_time,
        "build_time_s": build_time,
        # The BFC's gains (equilibrium, A, B, M, N, LQR) are computed once, at build time.
        "stabilizer_build_time_s": getattr(handles.stabilizer, "build_time_s", None),
        # The constrained BFC's QP counters (ticks, qp_active, qp_relaxed, qp_fallbacks, nan_guards).
        "stabilizer_stats": stabilizer_stats(handles, context),
        "realtime_factor": duration / wall_time if wall_time > 0 else None,
        "events": events[:200],
        "num_events": len(events),
        "contact_stiffness": handles.info.get("contact_stiffness"),
    }
    if getattr(handles, "reference", None) is not None:
        metrics["motion"] = motion_metrics(scenario, handles, log)
        if handles.reference.table.reference.schedule is not None:
            metrics["motion"]["contact_events"] = contact_event_metrics(handles, log)
            metrics["motion"]["single_support"] = single_support_metrics(handles, log)
    return metrics


def motion_metrics(scenario, handles, log) -> dict:
    """Tracking of the moving reference: the CoM error's RMS and maximum over the
    run, and each contact's normal force against its static share along the path (the split
    holding the CoM still at p(t)), in N and as a fraction of the robot's weight."""
    t = log["t"]
    table = handles.reference.table
    model = table.reference.model
    weight = float(model.mass * np.linalg.norm(model.gravity))
    err = np.linalg.norm(log["com_error"], axis=1)
    span = (t >= scenario.motion.start) & (t <= table.end_time)
    out = {
        "com_error_rms_m": float(np.sqrt(np.mean(err ** 2))) if len(t) else None,
        "com_error_max_m": float(err.max()) if len(t) else None,
        "path_start_s": scenario.motion.start,
        "reference_end_s": table.end_time,
        "weight_n": weight,
        "reference_build_time_s": getattr(handles.stabilizer, "motion_build_time_s", None),
        "contacts": {},
    }
    share = log.get("static_normal_forces")
    active = log.get("active_contacts")
    for k, name in enumerate(handles.contact_names):
        if share is None or not np.any(span):
            continue
        sel = span if active is None else span & (np.asarray(active)[:, k] >= 1.0 - 1e-9)
        if not np.any(sel):
            continue
        dev = np.abs(log["wrench_true"][sel, k, 2] - share[sel, k])
        out["contacts"][name] = {"normal_force_share_error_max_n": float(dev.max()),
                                 "normal_force_share_error_max_fraction": float(dev.max() / weight)}
    return out


def contact_event_metrics(handles, log) -> list[dict]:
    """Each contact event of the motion, on the reference's time τ (log
    `reference_time`): when it ran; for an addition, when its touch-down was planned and
    when the reference saw it (its join), the contact's peak normal force from the approach
    to 0.3 s after the join (the touch-down's), its normal force at the end of its load
    ramp, and its slip from the join to its next removal (the contact frame's tangential
    displacement)."""
    t = log["t"]
    tau = log.get("reference_time", t)
    names = handles.contact_names
    schedule = handles.reference.table.reference.schedule
    out = []
    for ev in schedule.events:
        k = ev.contact
        row = {"name": ev.name, "contact": names[k], "action": ev.action, "planned_start_s": ev.start}
        began = np.flatnonzero(tau >= ev.start)
        row["start_s"] = float(t[began[0]]) if len(began) else None
        done = np.flatnonzero(tau >= ev.end)
        row["end_s"] = float(t[done[0]]) if len(done) else None
        if ev.action == "add":
            fz = log["wrench_true"][:, k, 2]
            joined = np.flatnonzero(tau >= ev.touch_down_time)
            row["planned_touch_down_s"] = ev.touch_down_time
            row["joined_s"] = float(t[joined[0]]) if len(joined) else None
            if len(joined) and len(began):
                window = (t >= t[began[0]]) & (t <= t[joined[0]] + 0.3)
                row["touch_down_peak_n"] = float(fz[window].max())
                # Until the contact's next removal begins (then it is lifted, not slipping).
                later = [r.start for r in schedule.events if r.contact == k and r.action == "remove"
                         and r.start > ev.start]
                stop = np.flatnonzero(tau >= later[0]) if later else np.array([], int)
                end = int(stop[0]) if len(stop) else len(t)
                slip = np.linalg.norm(log["slip"][:, k] - log["slip"][joined[0], k], axis=-1)
                row["slip_since_join_max_m"] = float(slip[joined[0]:end].max())
            row["load_at_ramp_end_n"] = float(fz[done[0]]) if len(done) else None
        out.append(row)
    return out


def single_support_metrics(handles, log) -> dict:
    """While one contact alone is in the reduced model and the others are out: how long,
    and that contact's CoP margin and friction ratio (None if there was no such time)."""
    active = np.asarray(log["active_contacts"])
    t = log["t"]
    n_in = np.sum(active >= 1.0 - 1e-9, axis=1)
    alone = (n_in == 1) & (np.sum(active <= 1e-9, axis=1) == active.shape[1] - 1)
    if not np.any(alone):
        return {"duration_s": 0.0}
    k = int(np.argmax(active[np.flatnonzero(alone)[0]]))
    record = handles.contacts[handles.contact_names[k]]
    hx, hy = record.half_size
    cop = log["cop"][alone, k]
    margin = np.minimum(hx - np.abs(cop[:, 0]), hy - np.abs(cop[:, 1]))
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return {"contact": handles.contact_names[k], "duration_s": float(np.count_nonzero(alone) * dt),
            "cop_margin_min_m": float(np.nanmin(margin)),
            "friction_ratio_max": float(np.nanmax(log["friction_ratio"][alone, k]))}


def verdict_key(metrics: dict) -> str:
    """The run's outcome in one word (metrics.json `verdict`, docs/command_line.md).

    error, interrupted, timed_out (stopped at the wall-time limit of a batch run),
    fell, lost_contact (a contact's normal force below 1 N),
    slid (a loaded contact's friction ratio reached its μ: the Coulomb limit, where
    the contact slides), stood (simulated to the end with none of these), stopped.
    """
    contacts = (metrics.get("contacts") or {}).values()
    if metrics.get("error"):
        return "error"
    if metrics.get("interrupted"):
        return "interrupted"
    if metrics.get("timed_out"):
        return "timed_out"
    if metrics.get("fell"):
        return "fell"
    if any(c.get("lost_contact") for c in contacts):
        return "lost_contact"
    if any(c.get("slid") for c in contacts):
        return "slid"
    return "stood" if metrics.get("completed") else "stopped"


def write_log(out: Path, log: dict) -> None:
    np.savez_compressed(Path(out) / "log.npz", **log)


def write_metrics(out: Path, metrics: dict) -> None:
    """metrics.json, atomically: a temporary file in the same folder, then a rename."""
    out = Path(out)
    tmp = out / f".metrics.json.{os.getpid()}.tmp"
    try:
        tmp.write_text(json.dumps(_jsonable(metrics), indent=2))
        os.replace(tmp, out / "metrics.json")
    finally:
        if tmp.exists():
            tmp.unlink()


def write_outputs(out: Path, metrics: dict, log: dict) -> None:
    """log.npz, then metrics.json (atomically, last)."""
    write_log(out, log)
    write_metrics(out, metrics)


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
