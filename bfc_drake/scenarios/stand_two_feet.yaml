# Stand on both feet for 5 s under the hold stabilizer (foundation check).
# Corner patches, Table I (a) stiffness and damping. Statically stable for a rigid
# robot: per foot k_pitch = 397.6 N·m/rad, Σ 795 > m·g·h ≈ 589 N·m/rad (+35 %);
# roll 2·127.6 + 2·3e4·0.1² = 855 > 589.
name: stand_two_feet
description: Half-sitting on both feet, hold stabilizer, no push.
duration: 5.0
time_step: 0.001
control_period: 0.001
# The 2 x 2-cell corner patches (8 triangles each), the earlier default: on the SAP
# (stiction) plant the tangential near-rigid compliance of stiction grows as the
# number of contact polygons falls (SAP regularizes each polygon's friction), so the
# stands and the near-rigid pads keep the finer layout (docs/results/performance.md, "Contact tessellation").
contact_layout: corners_2x2
supports:
- {name: floor, kind: floor, position: [0, 0, 0]}
contacts:
- {name: RF, support: floor, position: [0.02, -0.1, 0.0], stiffness: 30000.0, damping: 1000.0}
- {name: LF, support: floor, position: [0.02, 0.1, 0.0], stiffness: 30000.0, damping: 1000.0}
initial:
  com: [0.02, 0.0, 0.78]
stabilizer: !HoldConfig {kp: 400.0, kd: 40.0, kp_rot: 400.0, kd_rot: 40.0}
record: true
