"""Random contacts for the split tests (tests/test_friction_split.py, tests/test_load_weighted_split.py)."""

import numpy as np
from scipy.spatial.transform import Rotation


def random_tilted_contact(rng):
    """(position, rotation, μ, half_size) of a contact tilted up to 35° from vertical (a support
    a hand or a foot could have), random yaw, μ in [0.3, 1] and a sole or palm of 6–24 by
    6–16 cm, within 0.4 m of the origin and up to 0.8 m high (in this order of draws)."""
    axis = rng.normal(size=3)
    R = (Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(0, np.radians(35))).as_matrix()
         @ Rotation.from_euler("z", rng.uniform(-np.pi, np.pi)).as_matrix())
    mu = rng.uniform(0.3, 1.0)
    half = (rng.uniform(0.03, 0.12), rng.uniform(0.03, 0.08))
    return rng.uniform([-0.4, -0.4, 0.0], [0.4, 0.4, 0.8]), R, mu, half
