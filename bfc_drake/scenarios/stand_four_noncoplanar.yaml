# Scenario (c) stance (paper §V.B, Fig. 2 right): feet on the floor, the right hand
# on a table, the left hand on a panel inclined 45° (non-coplanar contacts),
# Table I (c) stiffness and damping, hold stabilizer, no push.
name: stand_four_noncoplanar
description: Feet on the floor, right hand on a table, left hand on a 45° panel, hold stabilizer.
duration: 3.0
# The 2 x 2-cell corner patches (8 triangles each), the earlier default: on the SAP
# (stiction) plant the tangential near-rigid compliance of stiction grows as the
# number of contact polygons falls (SAP regularizes each polygon's friction), so the
# stands and the near-rigid pads keep the finer layout (docs/results/performance.md, "Contact tessellation").
contact_layout: corners_2x2
supports:
- {name: floor, kind: floor, position: [0, 0, 0]}
- {name: table, kind: table, position: [0.62, -0.3, 0.75]}
- {name: panel, kind: panel, position: [0.30, 0.45, 0.95], rpy_deg: [45, 0, 0]}
contacts:
- {name: RF, support: floor, position: [0.02, -0.1, 0.0], stiffness: 30000.0, damping: 4000.0}
- {name: LF, support: floor, position: [0.02, 0.1, 0.0], stiffness: 25000.0, damping: 3000.0}
- {name: RH, support: table, position: [0.40, -0.25, 0.75], stiffness: 20000.0, damping: 4000.0}
- {name: LH, support: panel, position: [0.30, 0.45, 0.95], rpy_deg: [45, 0, 0], free_yaw: true, stiffness: 10000.0, damping: 4000.0}
initial:
  com: [0.06, 0.0, 0.78]
stabilizer: !HoldConfig {}
# The hands close a kinematic loop through the environment, and friction holds every
# contact tangentially: the part of α_r − α that would slide a contact can never be
# tracked, and integrated it winds up internal forces until the stance breaks (it
# fell at 1.6 s with a pure integral). A leak of 20 /s bounds it.
torque: {passivity_lambda: 50.0, reference_leak: 20.0}
