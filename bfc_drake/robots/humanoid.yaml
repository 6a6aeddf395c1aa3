# The humanoid of models/humanoid.sdf (package bfc_models): a 77 kg robot with a floating
# base `pelvis` and 26 actuated joints, 6 per leg and 7 per arm (paper §V). Each sole and
# palm is a link welded to its limb; the weld is the 6-axis F/T sensor, and its child
# frame is the contact frame at the centre of the contact face (z along the normal from
# the environment into the limb).
model: package://bfc_models/humanoid.sdf
package_xmls: [../models/package.xml]  # relative to this file
base_body: pelvis
# The contact faces: the sole 0.23 x 0.13 m and the palm 0.105 x 0.135 m (x by y in the
# contact frame), the plates the model is made with (SOLE_SIZE and PALM_SIZE of
# bfc_drake/models/tools/make_model.py, which also sizes the patch meshes).
contacts:
  - {name: RF, kind: sole, side: r, body: r_sole, frame: RF_contact, weld: r_ankle_ft, size: [0.23, 0.13]}
  - {name: LF, kind: sole, side: l, body: l_sole, frame: LF_contact, weld: l_ankle_ft, size: [0.23, 0.13]}
  - {name: RH, kind: palm, side: r, body: r_palm, frame: RH_contact, weld: r_wrist_ft, size: [0.105, 0.135]}
  - {name: LH, kind: palm, side: l, body: l_palm, frame: LH_contact, weld: l_wrist_ft, size: [0.105, 0.135]}
# The joints' names are <side prefix><suffix>; a roll joint of the right side takes the
# opposite angle (the model is mirror-symmetric about its sagittal plane).
side_prefixes: {r: r_, l: l_}
mirrored_side: r
mirrored_joints: [roll]
# A half-sitting posture (paper Fig. 2a): the inverse kinematics' seed and the posture
# reference, by joint suffix (rad).
posture_seed:
  hip_pitch: -0.35
  knee: 0.70
  ankle_pitch: -0.35
  shoulder_pitch: 0.1
  shoulder_roll: 0.15
  elbow: -0.4
# An arm reaching forward to a support (scenarios b and c): the seed of a palm contact's arm.
reaching_arm:
  shoulder_pitch: -0.7
  shoulder_roll: 0.1
  elbow: -0.9
  wrist_pitch: 1.0
