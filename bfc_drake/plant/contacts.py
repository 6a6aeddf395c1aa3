"""`Contact`: one typed record per contact of the plant.

A contact's numbers come from three places: the scenario's `ContactConfig` (the
input: where the contact is placed, Table I's stiffness and damping, its friction),
the robot's `ContactSpec` (`robot.record`, the scenario's robot's `contacts`: which link
and frame carry it, the size of its face) and what the environment registered for it in the plant
(`environment.add_contacts`: the undeformed support surface, the hydroelastic
parameters, the 6-D stiffness and damping they give, the geometry ids). A `Contact`
holds all of it. It is built once per contact when the plant is assembled
(`assembly.assemble_plant`); the station keeps them (`loop.station.Station.contacts`,
in the scenario's order), and the controller's wiring, the replay markers and the
metrics take their values from it. The reduced model keeps its own belief about a
contact (`bfc.model.ReducedContact`).
"""

import dataclasses as dc

import numpy as np
from pydrake.math import RigidTransform

from bfc_drake.robot.contact_model import ContactStiffness, HydroelasticParameters


@dc.dataclass(frozen=True)
class Contact:
    """One contact as the plant has it (module docstring).

    Args:
        name: RF, LF, RH or LH.
        kind: `sole` or `palm` (the patch layout's shape).
        body: the robot link that carries the contact face (with `compliant_shear`
            its patches sit on a pad below this link).
        frame: the contact frame on that link: the F/T reading's and the CoP's frame.
        support: the visible support it rests on (the scenario's `SupportConfig` name).
        X_WC: the undeformed support surface's pose in world, z its outward normal.
        stiffness: the 6-D stiffness and damping the plant's contact gets, in the
            contact frame (`contact_model.effective_stiffness`).
        friction: the Coulomb friction coefficient μ.
        half_size: half the contact face's extent along the contact frame's x and y (m).
        params: the hydroelastic parameters Drake is given (`hydroelastic_parameters`).
        half_space_id: the GeometryId of its compliant half space.
        patch_ids: the GeometryIds of its rigid patches.
    """

    name: str
    kind: str
    body: str
    frame: str
    support: str
    X_WC: RigidTransform
    stiffness: ContactStiffness
    friction: float
    half_size: tuple[float, float]
    params: HydroelasticParameters
    half_space_id: object
    patch_ids: tuple = ()

    @property
    def normal(self) -> np.ndarray:
        """The support surface's outward normal, world."""
        return self.X_WC.rotation().col(2)

    @property
    def limits(self) -> tuple[float, float, float]:
        """(half length, half width, μ): the CoP box and the friction cone of the QPs."""
        return (*self.half_size, self.friction)
