"""The Pinocchio backend of the controller's kinematics (`plant/pinocchio_model.py`,
`kinematics.PinocchioKinematics`) against Drake's controller plant.

At 24 random states (a random base orientation and position, the joints uniform within
their limits, random velocities) every term the controllers read is compared with Drake's
own function for it: M, C v, τ_g, each contact frame's pose, world spatial Jacobian and
bias acceleration, the base's pose and angular velocity, the CoM, its velocity, Jacobian
and bias, and Ṁ (against Drake's exact derivative by AutoDiff). The tolerance is 1e-9
relative to the reference's largest entry, or absolute where that entry is below 1
(`assert_close`): measured, the largest differences are 1e-14 relative (Ṁ 2e-14). The
two backends' Coriolis matrices differ by the Drake backend's central difference of Ṁ
(2e-10 relative, measured), within 1e-9.

A closed loop of scenario (a) with each backend gives the same states and torques to
1e-9 (measured at 0.5 s: q 2e-14, v 9e-13, τ 3e-10 of 74 N·m) and the same metrics to
1e-8 (relative, absolute below 1; measured ≤ 1e-11), but for the two metrics of the
friction-optimal split (`min_friction_utilization_*`, `excess_friction_*`): they are the
optimum of an LP (`bfc.friction_split`) that DAQP solves to its tolerances, which turn
1e-12 differences of the wrenches into up to 1e-8 of u* (`excess_friction_max`: 6.5e-9
measured); they are held to 1e-6. Also: a joint actuator's reflected inertia, one
backend per controller plant, the scenario field's refusal, and no kernel compiled in a
Pinocchio loop's first ticks.
"""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from pydrake.autodiffutils import InitializeAutoDiff
from pydrake.multibody.tree import JacobianWrtVariable

from bfc_drake.config.errors import ScenarioError
from bfc_drake.config.loading import load_scenario
from bfc_drake.plant.kinematics import PinocchioKinematics, RobotKinematics, make_kinematics
from bfc_drake.robot.humanoid import BASE_BODY, CONTACTS, HUMANOID, make_controller_plant

NAMES = ["RF", "LF", "RH", "LH"]
SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
TOL = 1e-9
# Wall-clock fields: they measure the machine, not the run.
TIMINGS = {"wall_time_s", "build_time_s", "stabilizer_build_time_s", "realtime_factor",
           "reference_build_time_s"}
# The metrics of the friction-optimal split's LP, solved to DAQP's tolerances (module docstring).
LP_METRICS = ("min_friction_utilization", "excess_friction")


def assert_close(actual, reference, what, tol=TOL):
    """|actual − reference| ≤ tol·max(1, max |reference|): relative to the largest entry,
    absolute for quantities below 1."""
    actual, reference = np.asarray(actual, float), np.asarray(reference, float)
    scale = max(1.0, float(np.abs(reference).max(initial=0.0)))
    error = float(np.abs(actual - reference).max(initial=0.0))
    assert error <= tol * scale, f"{what}: differs by {error:.3g} (scale {scale:.3g})"


@pytest.fixture(scope="module")
def plant():
    return make_controller_plant()


def random_states(plant, count=24, seed=2024):
    """States x = (q, v): a uniformly random base orientation, base position in a 2 m
    cube, joints uniform within their limits, v ~ 2 N(0, 1)."""
    rng = np.random.default_rng(seed)
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    base = plant.GetBodyByName("pelvis").floating_positions_start()
    joints = np.ones(plant.num_positions(), bool)
    joints[base:base + 7] = False
    for _ in range(count):
        q = np.zeros(plant.num_positions())
        quat = rng.standard_normal(4)
        q[base:base + 4] = quat / np.linalg.norm(quat)
        q[base + 4:base + 7] = rng.uniform(-1.0, 1.0, 3)
        q[joints] = rng.uniform(np.maximum(lo[joints], -np.pi), np.minimum(hi[joints], np.pi))
        yield np.concatenate([q, 2.0 * rng.standard_normal(plant.num_velocities())])


def mass_matrix_derivative_by_autodiff(plant, x):
    """Drake's Ṁ = d/dt M(q(t)) along q̇ = N(q) v, exact: M's derivative by AutoDiff."""
    nq = plant.num_positions()
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, x)
    qdot = plant.MapVelocityToQDot(ctx, x[nq:])
    ad = plant.ToAutoDiffXd()
    ad_ctx = ad.CreateDefaultContext()
    ad.SetPositions(ad_ctx, InitializeAutoDiff(x[:nq], qdot.reshape(-1, 1)))
    M = ad.CalcMassMatrix(ad_ctx)
    return np.vectorize(lambda m: m.derivatives()[0] if m.derivatives().size else 0.0)(M)


def test_every_term_equals_drakes_at_random_states(plant):
    kin = make_kinematics(plant, HUMANOID.specs(NAMES), BASE_BODY, "pinocchio")
    assert isinstance(kin, PinocchioKinematics)
    ctx = plant.CreateDefaultContext()
    W, kV, zero = plant.world_frame(), JacobianWrtVariable.kV, np.zeros(3)
    frames = [plant.GetFrameByName(CONTACTS[n].frame) for n in NAMES]
    base = plant.GetBodyByName("pelvis")
    for i, x in enumerate(random_states(plant)):
        plant.SetPositionsAndVelocities(ctx, x)
        kin.set_state(x)
        M, Cv, tau_g = kin.dynamics()
        assert_close(M, plant.CalcMassMatrix(ctx), f"state {i}: M")
        assert_close(Cv, plant.CalcBiasTerm(ctx), f"state {i}: C v")
        assert_close(tau_g, plant.CalcGravityGeneralizedForces(ctx), f"state {i}: τ_g")
        R_WB, w_WB = kin.base_pose_velocity()
        assert_close(R_WB, base.EvalPoseInWorld(ctx).rotation().matrix(), f"state {i}: R_WB")
        assert_close(w_WB, base.EvalSpatialVelocityInWorld(ctx).rotational(), f"state {i}: ω_WB")
        p_com, v_com = kin.com()
        assert_close(p_com, plant.CalcCenterOfMassPositionInWorld(ctx), f"state {i}: p_com")
        assert_close(v_com, plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx), f"state {i}: v_com")
        J_com, a_com = kin.com_jacobian_bias()
        assert_close(J_com, plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, kV, W, W),
                     f"state {i}: J_com")
        assert_close(a_com, plant.CalcBiasCenterOfMassTranslationalAcceleration(ctx, kV, W, W),
                     f"state {i}: J̇_com v")
        terms = kin.model.evaluate(x)
        for k, (name, frame) in enumerate(zip(NAMES, frames, strict=True)):
            X_ref = frame.CalcPoseInWorld(ctx).GetAsMatrix34()
            assert_close(terms.X[k], X_ref, f"state {i}: X_W{name}")
            assert_close(terms.poses[k].GetAsMatrix34(), X_ref, f"state {i}: pose of {name}")
            assert_close(terms.J_W[k], plant.CalcJacobianSpatialVelocity(ctx, kV, frame, zero, W, W),
                         f"state {i}: J_W of {name}")
            assert_close(terms.A[k], plant.CalcBiasSpatialAcceleration(ctx, kV, frame, zero, W, W)
                         .get_coeffs(), f"state {i}: J̇v of {name}")
        assert_close(kin.mass_matrix_derivative(), mass_matrix_derivative_by_autodiff(plant, x),
                     f"state {i}: Ṁ")


def test_the_backends_give_the_controllers_the_same_numbers(plant):
    """The public outputs of both backends, and the Coriolis matrix of the torque layer:
    C v = bias, Ṁ − 2C skew, and the two C's within the Drake backend's Ṁ difference."""
    pin_kin = make_kinematics(plant, HUMANOID.specs(NAMES), BASE_BODY, "pinocchio")
    drake_kin = make_kinematics(plant, HUMANOID.specs(NAMES), BASE_BODY, "drake")
    rng = np.random.default_rng(5)
    for i, x in enumerate(random_states(plant, count=6, seed=7)):
        pin_kin.set_state(x)
        drake_kin.set_state(x)
        assert_close(pin_kin.contact_states(), drake_kin.contact_states(), f"state {i}: contact states")
        for a, b, what in zip(pin_kin.relative_jacobians(), drake_kin.relative_jacobians(),
                              ("J_rel", "J̇_rel v"), strict=True):
            assert_close(a, b, f"state {i}: {what}")
        R, w = pin_kin.base_pose_velocity()
        assert_close(R, drake_kin.base_pose_velocity()[0], f"state {i}: R_WB")
        np.testing.assert_array_equal(w, drake_kin.base_pose_velocity()[1])
        wrenches = rng.standard_normal(6 * len(NAMES))
        assert_close(pin_kin.generalized_contact_forces(wrenches),
                     drake_kin.generalized_contact_forces(wrenches), f"state {i}: Jᵀ F")
        for a, b in zip(pin_kin.world_jacobians(), drake_kin.world_jacobians(), strict=True):
            assert_close(a.J_W, b.J_W, f"state {i}: world Jacobian")
            assert_close(a.X_WC.GetAsMatrix34(), b.X_WC.GetAsMatrix34(), f"state {i}: X_WC")
        M, Cv, _ = pin_kin.dynamics()
        C = pin_kin.coriolis_matrix(M, Cv)
        assert_close(C, drake_kin.coriolis_matrix(*drake_kin.dynamics()[:2]), f"state {i}: C")
        v = x[plant.num_positions():]
        assert_close(C @ v, Cv, f"state {i}: C v")
        N = pin_kin.mass_matrix_derivative() - 2 * C
        assert_close(N + N.T, np.zeros_like(N), f"state {i}: Ṁ − 2C skew", tol=1e-12 * np.abs(M).max())


def test_pinocchio_kinematics_are_memoized_and_keep_the_drake_context(plant):
    kin = make_kinematics(plant, HUMANOID.specs(NAMES), BASE_BODY, "pinocchio")
    x = next(random_states(plant, count=1, seed=3))
    kin.set_state(x)
    M = kin.dynamics()[0]
    terms = kin._terms()
    kin.set_state(x.copy())
    assert kin.dynamics()[0] is M and kin._terms() is terms
    np.testing.assert_array_equal(plant.GetPositionsAndVelocities(kin.context), x)
    # A context set by hand (not memoized) reads the context, as the Drake backend does.
    fresh = make_kinematics(plant, HUMANOID.specs(NAMES), BASE_BODY, "pinocchio")
    plant.SetPositionsAndVelocities(fresh.context, x)
    assert_close(fresh.contact_states(), kin.contact_states(), "by hand")


def test_a_joint_actuators_reflected_inertia_is_pinocchios_armature():
    """Drake adds rotor inertia · gear ratio² to M's diagonal; the model carries it."""
    from pydrake.multibody.plant import MultibodyPlant

    from bfc_drake.plant.pinocchio_model import PinocchioRobotModel
    from bfc_drake.robot.humanoid import add_robot

    plant = MultibodyPlant(time_step=0.0)
    add_robot(plant)
    for k, i in enumerate(plant.GetJointActuatorIndices()):
        plant.get_joint_actuator(i).set_default_rotor_inertia(0.01 * (k + 1))
        plant.get_joint_actuator(i).set_default_gear_ratio(3.0)
    plant.Finalize()
    model = PinocchioRobotModel(plant, [CONTACTS[n].frame for n in NAMES])
    ctx = plant.CreateDefaultContext()
    for x in random_states(plant, count=2, seed=11):
        plant.SetPositionsAndVelocities(ctx, x)
        terms = model.evaluate(x)
        assert_close(terms.M, plant.CalcMassMatrix(ctx), "M with reflected inertia")
        assert_close(terms.Cv, plant.CalcBiasTerm(ctx), "C v with reflected inertia")


def test_one_backend_per_controller_plant():
    plant = make_controller_plant()
    RobotKinematics.set_backend(plant, "pinocchio")
    a = RobotKinematics.shared(plant, HUMANOID.specs(NAMES), BASE_BODY)
    assert isinstance(a, PinocchioKinematics)
    assert RobotKinematics.shared(plant, HUMANOID.specs(NAMES[:2]), BASE_BODY).backend == "pinocchio"
    with pytest.raises(ValueError, match="already use the 'pinocchio' model"):
        RobotKinematics.set_backend(plant, "drake")
    with pytest.raises(ValueError, match="unknown controller model 'mujoco'"):
        RobotKinematics.set_backend(make_controller_plant(), "mujoco")
    other = make_controller_plant()
    assert type(RobotKinematics.shared(other, HUMANOID.specs(NAMES), BASE_BODY)) is RobotKinematics


def test_an_unknown_controller_model_names_the_file_and_the_field():
    path = SCENARIOS / "a_two_feet_push.yaml"
    with pytest.raises(ScenarioError, match=rf"{path}: field 'controller_model': unknown model 'mujoco', "
                                            r"allowed: \['drake', 'pinocchio'\]"):
        load_scenario(path, ["controller_model=mujoco"])
    assert load_scenario(path).controller_model == "pinocchio"  # the default
    assert load_scenario(path, ["controller_model=drake"]).controller_model == "drake"


def _numbers(tree, prefix=""):
    """{dotted path: number} of a metrics tree, the wall-clock fields left out."""
    out = {}
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else None
    if items is None:
        return {prefix: tree} if isinstance(tree, int | float) and not isinstance(tree, bool) else {}
    for key, value in items:
        if key not in TIMINGS:
            out.update(_numbers(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


@pytest.mark.slow
def test_a_closed_loop_is_the_same_with_either_backend():
    """Scenario (a) for 0.5 s: the state and torque logs within 1e-9, the metrics within
    1e-8 (the friction split's LP's within 1e-6; module docstring); the estimator, the QP
    and the torque layer share one Pinocchio kinematics."""
    from bfc_drake.loop.simulate import run

    runs = {}
    for backend in ("drake", "pinocchio"):
        scenario = load_scenario(SCENARIOS / "a_two_feet_push.yaml",
                                 ["record=false", "duration=0.5", f"controller_model={backend}"])
        runs[backend] = run(scenario, None, progress=False)
    h = runs["pinocchio"].handles
    assert isinstance(h.estimator._kin, PinocchioKinematics)
    assert h.estimator._kin is h.qp._kin is h.torque._kin
    assert type(runs["drake"].handles.qp._kin) is RobotKinematics
    drake, pin = _numbers(runs["drake"].metrics), _numbers(runs["pinocchio"].metrics)
    assert drake.keys() == pin.keys() and drake["duration_s"] == pytest.approx(0.5, abs=2e-3)
    for key, value in drake.items():
        tol = 1e-6 if key.startswith(LP_METRICS) else 1e-8
        assert abs(pin[key] - value) <= tol * max(1.0, abs(value)), (key, value, pin[key])
    for key in ("q", "v", "tau"):
        assert_close(runs["pinocchio"].log[key], runs["drake"].log[key], f"log {key}")


@pytest.mark.slow
def test_a_pinocchio_loop_compiles_no_kernel_after_its_build():
    """The build loads every compiled kernel (`compiled_kernels.warm_up`, and the model's
    own at its construction) for the argument layouts the Pinocchio backend passes (M and
    Ṁ column-major, as Drake's): its first ticks add no specialization (a fresh process)."""
    script = textwrap.dedent("""
        from pydrake.systems.analysis import Simulator
        from bfc_drake.config.loading import load_scenario
        from bfc_drake.loop.diagram import build_diagram, set_initial_state
        from bfc_drake.math import compiled_kernels
        from bfc_drake.plant import pinocchio_model

        def signatures():
            return {f"{m.__name__}.{k}": set(f.signatures) for m in (compiled_kernels, pinocchio_model)
                    for k, f in vars(m).items() if hasattr(f, "signatures")}

        h = build_diagram(load_scenario("scenarios/a_two_feet_push.yaml", ["controller_model=pinocchio"]))
        before = signatures()
        sim = Simulator(h.diagram)
        set_initial_state(h, sim.get_mutable_context())
        sim.Initialize()
        sim.AdvanceTo(0.005)
        after = signatures()
        extra = {k: after[k] - before[k] for k in after if after[k] - before[k]}
        print("extra:", extra)
        assert not extra
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                         cwd=SCENARIOS.parent)
    assert res.returncode == 0, res.stdout + res.stderr
