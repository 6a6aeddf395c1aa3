#!/usr/bin/env python3
"""The BFC along a moving reference (§VI) on the reduced model: static K, TVLQR, scheduled K.

Scenario (d), a weight shift: scenario (a)'s two-feet stance (its contacts, CoM, Table I (a)
stiffness and damping, `model_error`), the CoM moving 80 % of the way toward the left foot in
1.5 s, holding 1 s and returning in 1.5 s (minimum jerk). The reference x*(t), u*(t)
(`bfc.motion.reference`) and three gains for u = u* − K(t) y^Δ (`bfc.motion.tvlqr`): the static K of
today's BFC, the time-varying LQR and gains scheduled every 10 % of the way. Each closes the
loop on the nonlinear reduced model (bfc/model.py, RK4, control held over each 1 ms period):

- nominal: the plant is the controller's model, no perturbation;
- perturbed + model error: the plant's stiffness/damping are the true ones (the controller
  believes them 20 % / 10 % low, `model_error`), the CoM starts 5 mm off in x and y with
  0.05 m/s along x, the feet where the reference has them.

Printed: a Markdown table of the CoM tracking error (RMS, max, mm), each foot's largest
normal-force deviation from its static share at p(t) (% of the weight) and the design time.
Mass and inertia are the reduced-model tests' (77 kg, diag(8, 7, 2) kg m², tests/test_reduced_model.py).

    python diagrams/motion_gain_study.py [--profile minimum_jerk|minimum_snap] [--dt 0.001]
"""

import argparse
import time
from pathlib import Path

import numpy as np
import yaml

from bfc_drake.bfc.design import design_balance_force_controller
from bfc_drake.bfc.equilibrium import static_equilibrium
from bfc_drake.bfc.model import ReducedContact, contact_world_kinematics, state_from_world
from bfc_drake.bfc.motion.feasibility import check_feasibility
from bfc_drake.bfc.motion.path import CoMKeyframePath, CoMMove, point_toward
from bfc_drake.bfc.motion.reference import MotionReference
from bfc_drake.bfc.motion.tvlqr import (
    BlendedLqrWeights,
    StaticGain,
    scheduled_gains,
    simulate_tracking,
    time_varying_lqr,
)

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "a_two_feet_push.yaml"
MASS = 77.0
INERTIA = np.diag([8.0, 7.0, 2.0])
FOOT = (0.115, 0.065)
ROTATIONAL = (400.0, 15.0)  # Table I (a): K_tp (N·m/rad), K_td (N·m·s/rad)


def _load(path: Path) -> dict:
    class _Loader(yaml.SafeLoader):
        pass

    _Loader.add_multi_constructor("!", lambda loader, tag, node: loader.construct_mapping(node))
    return yaml.load(path.read_text(), Loader=_Loader)


def contacts(scn: dict, stiffness_error: float, damping_error: float) -> list[ReducedContact]:
    k_tp, k_td = ROTATIONAL
    out = []
    for c in scn["contacts"]:
        ks, kd = (1 - stiffness_error), (1 - damping_error)
        out.append(ReducedContact(c["name"], c["position"], np.eye(3), c["stiffness"] * ks, c["damping"] * kd,
                                  k_tp * ks, k_td * kd, mu=0.7, half_size=FOOT))
    return out


def study(profile: str, dt: float, method: str = "drake") -> list[dict]:
    scn = _load(SCENARIO)
    com0 = np.array(scn["initial"]["com"], float)
    err = scn.get("model_error", {})
    st = scn["stabilizer"]
    left = next(c for c in scn["contacts"] if c["name"] == "LF")
    goal = point_toward(com0, left["position"], 0.8)
    path = CoMKeyframePath.from_moves(com0, [CoMMove(goal, 1.5, 1.0, "shift_left"),
                                             CoMMove(com0, 1.5, 0.0, "return")], profile=profile)
    rows = []
    for condition, se, de, dp, dv in (("nominal", 0.0, 0.0, np.zeros(3), np.zeros(3)),
                                      ("perturbed + model error", err.get("stiffness", 0.0),
                                       err.get("damping", 0.0), np.array([0.005, 0.005, 0.0]),
                                       np.array([0.05, 0.0, 0.0]))):
        believed = contacts(scn, se, de)
        gains = design_balance_force_controller(MASS, INERTIA, com0, np.eye(3), believed,
                                                Q_com=tuple(st["q_com"]), Q_c=tuple(st["q_contact"]),
                                                P=st["p_contact"], w_f=tuple(st["w_f"]), w_t=tuple(st["w_t"]))
        weights = BlendedLqrWeights.from_gains(gains)
        t = time.perf_counter()
        ref = MotionReference.from_gains(gains, path)
        t_ref = time.perf_counter() - t
        feas = check_feasibility(ref)
        truth = static_equilibrium(MASS, INERTIA, com0, np.eye(3), contacts(scn, 0.0, 0.0)).model
        times = np.arange(int(round((ref.end_time - ref.start_time) / dt)) + 1) * dt + ref.start_time
        samples = [ref.sample(tk) for tk in times]
        coarse = times[::10]
        share = np.stack([ref.static_share(ref.path.position(tk))[:, 2] for tk in coarse])
        share = np.stack([np.interp(times, coarse, share[:, i]) for i in range(share.shape[1])], axis=1)
        x_ref0 = samples[0].x_star
        _, pc, Rc, _, _ = contact_world_kinematics(x_ref0)
        x0 = state_from_world(x_ref0.p_com + dp, dv, x_ref0.R, np.zeros(3), pc, Rc)
        t = time.perf_counter()
        tv = time_varying_lqr(ref, weights, method=method)
        t_tv = time.perf_counter() - t
        sg = scheduled_gains(ref, weights)
        for g, design in ((StaticGain(gains.K, gains.build_time_s["total"]), gains.build_time_s["total"]),
                          (tv, t_tv), (sg, sg.design_time_s)):
            run = simulate_tracking(truth, ref.model, samples, g, weights.w_diag, x0, dt)
            e = run.com_error
            k = len(run.times)
            dfz = np.abs(run.wrenches_local[:k, :, 2] - share[:k]) / (MASS * 9.81)
            rows.append(dict(condition=condition, gains=g.label, rms=1e3 * np.sqrt(np.mean(e ** 2)),
                             max=1e3 * e.max(), dfz=100 * dfz.max(axis=0), design=design,
                             bounded=k == len(samples) and e.max() < 0.1, reference=t_ref,
                             feasible=feas.feasible))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default="minimum_jerk")
    ap.add_argument("--dt", type=float, default=0.001)
    ap.add_argument("--method", choices=("drake", "scipy"), default="drake",
                    help="the TVLQR's Riccati solve: Drake's FiniteHorizonLinearQuadraticRegulator "
                         "(default) or scipy's solve_ivp (faster; the tests')")
    a = ap.parse_args()
    rows = study(a.profile, a.dt, a.method)
    print(f"Scenario (d) on the reduced model, {a.profile} path, control period {a.dt * 1e3:g} ms "
          f"(reference built in {rows[0]['reference']:.2f} s; feasible: {rows[0]['feasible']})\n")
    print("| condition | gains | CoM RMS (mm) | CoM max (mm) | max ΔF_z RF / LF (% of weight) | "
          "design (s) | bounded |")
    print("|---|---|---:|---:|---:|---:|---|")
    for r in rows:
        print(f"| {r['condition']} | {r['gains']} | {r['rms']:.3f} | {r['max']:.3f} | "
              f"{r['dfz'][0]:.2f} / {r['dfz'][1]:.2f} | {r['design']:.2f} | "
              f"{'yes' if r['bounded'] else 'no'} |")


if __name__ == "__main__":
    main()
