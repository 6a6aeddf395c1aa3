# Scenario (a) on near-rigid pads: k = 1e6 N/m, c = 1e4 N·s/m per foot (critical
# damping is about 2·sqrt(k·38 kg) = 1.2e4). The feet-damping baseline is known to
# balance there; this is the check that the baseline is implemented right before it
# is judged on the soft pads of scenario (a). Same push, noise, model error, gains and
# torque layer as a_two_feet_push.yaml.
base: a_two_feet_push.yaml
name: a_two_feet_push_rigid
description: Scenario (a) on near-rigid pads (k = 1e6 N/m), where the feet-damping baseline is known to work.
# The SAP plant (near-rigid stiction), not (a)'s regularized friction.
plant: {friction_model: stiction}
# The 2 x 2-cell corner patches (8 triangles each), the earlier default: on the SAP
# (stiction) plant the tangential near-rigid compliance of stiction grows as the
# number of contact polygons falls (SAP regularizes each polygon's friction), so the
# stands and the near-rigid pads keep the finer layout (docs/results/performance.md, "Contact tessellation").
contact_layout: corners_2x2
contacts:
- {name: RF, support: floor, position: [0.02, -0.1, 0.0], stiffness: 1000000.0, damping: 10000.0}
- {name: LF, support: floor, position: [0.02, 0.1, 0.0], stiffness: 1000000.0, damping: 10000.0}
