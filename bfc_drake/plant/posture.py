"""The initial posture of a scenario: the robot's IK solution on its contacts."""

from pydrake.multibody.plant import MultibodyPlant

from bfc_drake.config.motion import initially_free_contacts
from bfc_drake.config.schema import Scenario
from bfc_drake.plant.environment import static_normal_loads
from bfc_drake.robot.posture import InitialPosture, contact_pose_target, solve_initial_posture


def initial_posture(scenario: Scenario, controller_plant: MultibodyPlant) -> InitialPosture:
    """IK of the scenario's robot (`Scenario.robot`, whose model `controller_plant` holds)
    from the contact placements, each pressed by its static deflection (its static
    normal load, `environment.static_normal_loads`, over its stiffness); a contact that
    starts free (its first `motion.contacts` event an addition) is placed its event's
    `height` above its site along the site's normal, and carries nothing."""
    mass = controller_plant.CalcTotalMass(controller_plant.CreateDefaultContext())
    targets = {c.name: contact_pose_target(c.position, c.rpy_deg) for c in scenario.contacts}
    free = initially_free_contacts(scenario.motion)
    if scenario.initial.preload:
        fn = static_normal_loads(scenario, mass, [targets[c.name] for c in scenario.contacts],
                                 loaded=[c.name not in free for c in scenario.contacts])
        for c, f in zip(scenario.contacts, fn, strict=True):
            X = targets[c.name]
            depth = max(f, 0.0) / c.stiffness
            targets[c.name] = type(X)(X.rotation(), X.translation() - depth * X.rotation().col(2))
    for name, height in free.items():
        X = targets[name]
        targets[name] = type(X)(X.rotation(), X.translation() + height * X.rotation().col(2))
    free_yaw = [c.name for c in scenario.contacts if c.free_yaw]
    return solve_initial_posture(
        scenario.robot.load(), controller_plant, targets, scenario.initial.com, scenario.initial.base_rpy_deg,
        free_yaw=free_yaw,
    )
