"""The humanoid preset (`bfc_drake/robots/humanoid.yaml`) as the module names it had.

`HUMANOID` is the preset's `Robot`; `ROBOT_URL`, `BASE_BODY`, `CONTACTS`,
`HALF_SITTING`, `REACHING_ARM`, `SOLE_SIZE` and `PALM_SIZE` are its fields, and the
functions are the robot-generic ones (`record`, `posture`, `reach`) bound to it: for the
tests, the diagrams' studies and the tools, which study this robot. The package's
subpackages take the robot of their scenario instead (`Scenario.robot`); an import-linter
contract (pyproject.toml) keeps them from importing this module.
"""

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant

from bfc_drake.robot.posture import (  # noqa: F401 - re-exported
    InitialPosture,
    InitialPostureError,
    contact_pose_target,
)
from bfc_drake.robot.posture import nominal_positions as _nominal_positions
from bfc_drake.robot.posture import solve_initial_posture as _solve_initial_posture
from bfc_drake.robot.presets import load_preset
from bfc_drake.robot.reach import KinematicReach
from bfc_drake.robot.reach import kinematic_reach as _kinematic_reach
from bfc_drake.robot.record import ContactSpec  # noqa: F401 - re-exported

HUMANOID = load_preset("humanoid")
ROBOT_URL = HUMANOID.model_url
BASE_BODY = HUMANOID.base_body
CONTACTS = HUMANOID.contacts
HALF_SITTING = HUMANOID.posture_seed
REACHING_ARM = HUMANOID.reaching_arm
SOLE_SIZE = CONTACTS["RF"].size
PALM_SIZE = CONTACTS["RH"].size


def add_robot(plant: MultibodyPlant):
    """Parse the humanoid into `plant` and return its model instance (`Robot.add_to`)."""
    return HUMANOID.add_to(plant)


def make_controller_plant() -> MultibodyPlant:
    """A continuous plant with only the humanoid (`Robot.make_controller_plant`)."""
    return HUMANOID.make_controller_plant()


def nominal_positions(plant: MultibodyPlant, base_height: float = 0.78, reaching=()) -> np.ndarray:
    """q of the half-sitting seed (`posture.nominal_positions`)."""
    return _nominal_positions(HUMANOID, plant, base_height, reaching)


def kinematic_reach() -> KinematicReach:
    """The humanoid's `reach.KinematicReach`."""
    return _kinematic_reach(HUMANOID)


def solve_initial_posture(plant: MultibodyPlant, contact_targets: dict[str, RigidTransform],
                          com_target: np.ndarray, *args, **kwargs) -> InitialPosture:
    """The humanoid's `posture.solve_initial_posture`."""
    return _solve_initial_posture(HUMANOID, plant, contact_targets, com_target, *args, **kwargs)
