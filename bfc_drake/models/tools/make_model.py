#!/usr/bin/env python3
"""Generate ``models/humanoid.sdf`` and the contact-patch meshes ``models/meshes/*.obj``.

The generated files are committed; nothing reads this script at run time.
Re-run it after changing a number here, then commit its output:

    python models/tools/make_model.py            # writes into models/
    python models/tools/make_model.py --out DIR  # writes into DIR/ (DIR/meshes/)

``tests/test_model.py`` regenerates into a temporary directory and checks the
committed files are identical, so the two cannot drift apart.

Conventions (see the header comment of the generated SDF):
  * x forward, y left, z up at the zero configuration; all joint frames are
    aligned with their parent link at zero, joint axes along +x/+y/+z.
  * Every link has ``<pose relative_to="its parent joint">`` and every joint has
    ``<pose relative_to="its parent link">`` (so a joint frame coincides with
    its child link frame; the reaction wrench of a weld is reported there).
  * Inertias are solid box/cylinder/sphere formulas about the CoM.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

# The patch meshes' generators (also used at run time for a robot's own face sizes).
from bfc_drake.robot.patch_meshes import corners_obj, patch_obj

MODELS_DIR = Path(__file__).resolve().parents[1]

# ----------------------------------------------------------------------------
# Dimensions (m)
# ----------------------------------------------------------------------------
HIP_Y = 0.10  # lateral offset of each hip from the pelvis origin
HIP_Z = -0.05  # hip joints' centre below the pelvis origin
THIGH_LENGTH = 0.36
SHANK_LENGTH = 0.36
ANKLE_TO_SOLE = (0.02, 0.0, -0.08)  # sole-surface centre from the ankle joints
WAIST_Z = 0.10  # torso origin above the pelvis origin
NECK_Z = 0.42  # head origin above the torso origin
SHOULDER_Y = 0.20
SHOULDER_Z = 0.30  # shoulders from the torso origin
UPPER_ARM_LENGTH = 0.28
FOREARM_LENGTH = 0.25
WRIST_TO_PALM = 0.10  # palm-surface centre below the wrist joints

SOLE_SIZE = (0.23, 0.13)  # contact face, x by y
PALM_SIZE = (0.105, 0.135)  # contact face, x by y
PLATE_THICKNESS = 0.03  # visual/inertial thickness of the sole and palm plates
PLATE_GAP = 0.001  # the plates' visual bottom sits this far above the surface

# Contact patches: (file stem, size x, size y, cells x, cells y)
PATCHES = [
    ("patch_2cm_1x1", 0.02, 0.02, 1, 1),  # the corner patches (`corners`, the default)
    ("patch_2cm_2x1", 0.02, 0.02, 2, 1),  # `corners_2x1`
    ("patch_2cm_2x2", 0.02, 0.02, 2, 2),  # `corners_2x2`, the earlier default
    ("sole_flat_8x4", SOLE_SIZE[0], SOLE_SIZE[1], 8, 4),
    ("palm_flat_4x4", PALM_SIZE[0], PALM_SIZE[1], 4, 4),
]

# ----------------------------------------------------------------------------
# Joint limits: name suffix -> (axis, lower, upper, effort); velocity for all.
# ----------------------------------------------------------------------------
VELOCITY_LIMIT = 10.0  # rad/s
LEG_JOINTS = [
    ("hip_yaw", "z", -0.8, 0.8, 300.0),
    ("hip_roll", "x", -0.6, 0.6, 300.0),
    ("hip_pitch", "y", -2.0, 0.8, 300.0),
    ("knee", "y", -0.05, 2.5, 300.0),
    ("ankle_pitch", "y", -1.0, 1.0, 200.0),
    ("ankle_roll", "x", -0.6, 0.6, 200.0),
]
# Elbow: flexion is NEGATIVE. A rotation of -q about +y turns the hanging
# forearm (-z) towards +x, i.e. the forearm bends forward for q < 0.
ARM_JOINTS = [
    ("shoulder_pitch", "y", -3.0, 1.5, 150.0),
    ("shoulder_roll", "x", -2.0, 2.0, 150.0),
    ("shoulder_yaw", "z", -2.0, 2.0, 150.0),
    ("elbow", "y", -2.5, 0.05, 100.0),
    ("wrist_yaw", "z", -1.6, 1.6, 60.0),
    ("wrist_pitch", "y", -1.6, 1.6, 60.0),
    ("wrist_roll", "x", -1.6, 1.6, 60.0),
]
AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}

# ----------------------------------------------------------------------------
# Colours (RGBA)
# ----------------------------------------------------------------------------
BODY = (0.75, 0.77, 0.80, 1.0)
TRUNK = (0.25, 0.40, 0.65, 1.0)
JOINT = (0.20, 0.20, 0.22, 1.0)
SKIN = (0.90, 0.78, 0.65, 1.0)
CONTACT = (0.10, 0.10, 0.10, 1.0)
ACCENT = (0.85, 0.45, 0.15, 1.0)

ROLL_90 = (math.pi / 2, 0.0, 0.0)  # cylinder axis z -> along y
PITCH_90 = (0.0, math.pi / 2, 0.0)  # cylinder axis z -> along x


# ----------------------------------------------------------------------------
# Inertia formulas (about the CoM, principal axes along the link frame)
# ----------------------------------------------------------------------------
def box_inertia(m, sx, sy, sz):
    return (m * (sy**2 + sz**2) / 12, m * (sx**2 + sz**2) / 12, m * (sx**2 + sy**2) / 12)


def cylinder_inertia(m, r, length):
    """Solid cylinder along z."""
    i_t = m * (3 * r**2 + length**2) / 12
    return (i_t, i_t, m * r**2 / 2)


def sphere_inertia(m, r):
    i = 2 * m * r**2 / 5
    return (i, i, i)


# ----------------------------------------------------------------------------
# Geometry helpers: (kind, dims, xyz, rpy[, rgba])
# ----------------------------------------------------------------------------
def box(size, xyz=(0, 0, 0), rpy=(0, 0, 0), rgba=BODY):
    return ("box", tuple(size), tuple(xyz), tuple(rpy), rgba)


def cylinder(r, length, xyz=(0, 0, 0), rpy=(0, 0, 0), rgba=BODY):
    return ("cylinder", (r, length), tuple(xyz), tuple(rpy), rgba)


def capsule(r, length, xyz=(0, 0, 0), rpy=(0, 0, 0), rgba=BODY):
    return ("capsule", (r, length), tuple(xyz), tuple(rpy), rgba)


def sphere(r, xyz=(0, 0, 0), rgba=BODY):
    return ("sphere", (r,), tuple(xyz), (0, 0, 0), rgba)


def fmt(x):
    """Compact, exact-enough number formatting (no '-0')."""
    if abs(x) < 1e-15:
        return "0"
    s = f"{x:.9g}"
    return s


def fmt_vec(v):
    return " ".join(fmt(float(x)) for x in v)


def geometry_xml(kind, dims, indent):
    pad = " " * indent
    if kind == "box":
        inner = f"<box><size>{fmt_vec(dims)}</size></box>"
    elif kind == "sphere":
        inner = f"<sphere><radius>{fmt(dims[0])}</radius></sphere>"
    elif kind in ("cylinder", "capsule"):
        inner = (
            f"<{kind}><radius>{fmt(dims[0])}</radius>"
            f"<length>{fmt(dims[1])}</length></{kind}>"
        )
    else:
        raise ValueError(kind)
    return f"{pad}<geometry>{inner}</geometry>\n"


# ----------------------------------------------------------------------------
# Model description
# ----------------------------------------------------------------------------
class Link:
    def __init__(self, name, mass, com, inertia, visuals=(), collisions=()):
        self.name = name
        self.mass = mass
        self.com = com
        self.inertia = inertia
        self.visuals = list(visuals)
        self.collisions = list(collisions)


class Joint:
    def __init__(self, name, kind, parent, child, xyz=(0, 0, 0), axis=None,
                 lower=None, upper=None, effort=None):
        self.name = name
        self.kind = kind
        self.parent = parent
        self.child = child
        self.xyz = xyz
        self.axis = axis
        self.lower = lower
        self.upper = upper
        self.effort = effort


def revolute(side, name, table, parent, child, xyz):
    """The revolute joint `{side}_{name}` with its axis and limits from `table`."""
    (ax, lo, up, eff), = [row[1:] for row in table if row[0] == name]
    return Joint(f"{side}_{name}", "revolute", parent, child, xyz, AXES[ax], lo, up, eff)


def build_model():
    """Returns (links, joints, frames) in tree order; links[i] is the child of
    joints[i - 1] (links[0] is the floating base)."""
    links = []
    joints = []

    def add(joint, link):
        joints.append(joint)
        links.append(link)

    # --- trunk -------------------------------------------------------------
    pelvis_box = (0.20, 0.28, 0.14)
    links.append(Link(
        "pelvis", 10.0, (0, 0, 0), box_inertia(10.0, *pelvis_box),
        visuals=[box(pelvis_box, rgba=TRUNK)],
        collisions=[box(pelvis_box)],
    ))
    torso_box = (0.22, 0.32, 0.40)
    torso_col = (0.20, 0.30, 0.40)  # narrower than the visual: arms clear it
    add(Joint("waist", "fixed", "pelvis", "torso", (0, 0, WAIST_Z)),
        Link("torso", 22.6, (0, 0, 0.20), box_inertia(22.6, *torso_box),
             visuals=[box(torso_box, (0, 0, 0.20), rgba=TRUNK),
                      cylinder(0.09, 0.06, (0, 0, 0.0), rgba=JOINT),
                      box((0.02, 0.20, 0.10), (0.11, 0, 0.28), rgba=ACCENT)],
             collisions=[box(torso_col, (0, 0, 0.20))]))
    add(Joint("neck", "fixed", "torso", "head", (0, 0, NECK_Z)),
        Link("head", 4.0, (0, 0, 0.12), sphere_inertia(4.0, 0.10),
             visuals=[sphere(0.10, (0, 0, 0.12), rgba=SKIN),
                      cylinder(0.04, 0.05, (0, 0, 0.0), rgba=JOINT),
                      box((0.02, 0.12, 0.03), (0.09, 0, 0.14), rgba=CONTACT)],
             collisions=[sphere(0.10, (0, 0, 0.12))]))

    # --- legs --------------------------------------------------------------
    for s, sign in (("r", -1.0), ("l", 1.0)):
        def leg_joint(n, parent, child, xyz=(0, 0, 0), s=s):
            return revolute(s, n, LEG_JOINTS, parent, child, xyz)

        add(leg_joint("hip_yaw", "pelvis", f"{s}_hip_yaw_link", (0, sign * HIP_Y, HIP_Z)),
            Link(f"{s}_hip_yaw_link", 1.5, (0, 0, 0), cylinder_inertia(1.5, 0.05, 0.08),
                 visuals=[cylinder(0.045, 0.06, (0, 0, 0.02), rgba=JOINT)]))
        add(leg_joint("hip_roll", f"{s}_hip_yaw_link", f"{s}_hip_roll_link"),
            Link(f"{s}_hip_roll_link", 1.5, (0, 0, 0), box_inertia(1.5, 0.10, 0.10, 0.10),
                 visuals=[cylinder(0.045, 0.10, rpy=PITCH_90, rgba=JOINT)]))
        add(leg_joint("hip_pitch", f"{s}_hip_roll_link", f"{s}_thigh"),
            Link(f"{s}_thigh", 6.0, (0, 0, -THIGH_LENGTH / 2),
                 cylinder_inertia(6.0, 0.065, THIGH_LENGTH),
                 visuals=[capsule(0.06, THIGH_LENGTH - 0.12, (0, 0, -THIGH_LENGTH / 2)),
                          cylinder(0.05, 0.11, rpy=ROLL_90, rgba=JOINT)],
                 collisions=[capsule(0.06, THIGH_LENGTH - 0.14, (0, 0, -THIGH_LENGTH / 2))]))
        # Shank collision: centre 0.15 m below the knee, capsule 0.20 + 2*0.05
        # long -> bottom 0.30 m below the knee = 0.06 m above the ankle axis
        # = 0.14 m above the sole surface (spec: >= 0.10 m).
        add(leg_joint("knee", f"{s}_thigh", f"{s}_shank", (0, 0, -THIGH_LENGTH)),
            Link(f"{s}_shank", 3.5, (0, 0, -SHANK_LENGTH / 2),
                 cylinder_inertia(3.5, 0.05, SHANK_LENGTH),
                 visuals=[capsule(0.05, SHANK_LENGTH - 0.10, (0, 0, -SHANK_LENGTH / 2)),
                          cylinder(0.055, 0.10, rpy=ROLL_90, rgba=JOINT)],
                 collisions=[capsule(0.05, 0.20, (0, 0, -0.15))]))
        add(leg_joint("ankle_pitch", f"{s}_shank", f"{s}_ankle_pitch_link",
                      (0, 0, -SHANK_LENGTH)),
            Link(f"{s}_ankle_pitch_link", 0.5, (0, 0, 0), sphere_inertia(0.5, 0.04),
                 visuals=[cylinder(0.035, 0.08, rpy=ROLL_90, rgba=JOINT)]))
        add(leg_joint("ankle_roll", f"{s}_ankle_pitch_link", f"{s}_ankle_roll_link"),
            Link(f"{s}_ankle_roll_link", 1.0, (0.01, 0, -0.035),
                 box_inertia(1.0, 0.10, 0.08, 0.05),
                 visuals=[box((0.12, 0.09, 0.04), (0.02, 0, -0.035), rgba=JOINT),
                          cylinder(0.03, 0.09, rpy=PITCH_90, rgba=JOINT)]))
        # The F/T sensor weld; its frame is the sole-surface centre.
        plate_z = PLATE_GAP + PLATE_THICKNESS / 2
        add(Joint(f"{s}_ankle_ft", "fixed", f"{s}_ankle_roll_link", f"{s}_sole",
                  ANKLE_TO_SOLE),
            Link(f"{s}_sole", 0.2, (0, 0, plate_z),
                 box_inertia(0.2, SOLE_SIZE[0], SOLE_SIZE[1], PLATE_THICKNESS),
                 visuals=[box((SOLE_SIZE[0], SOLE_SIZE[1], PLATE_THICKNESS),
                              (0, 0, plate_z), rgba=CONTACT)]))

    # --- arms --------------------------------------------------------------
    for s, sign in (("r", -1.0), ("l", 1.0)):
        def arm_joint(n, parent, child, xyz=(0, 0, 0), s=s):
            return revolute(s, n, ARM_JOINTS, parent, child, xyz)

        add(arm_joint("shoulder_pitch", "torso", f"{s}_shoulder_pitch_link",
                      (0, sign * SHOULDER_Y, SHOULDER_Z)),
            Link(f"{s}_shoulder_pitch_link", 1.0, (0, 0, 0), sphere_inertia(1.0, 0.05),
                 visuals=[sphere(0.055, rgba=JOINT)]))
        add(arm_joint("shoulder_roll", f"{s}_shoulder_pitch_link", f"{s}_shoulder_roll_link"),
            Link(f"{s}_shoulder_roll_link", 0.8, (0, 0, 0), sphere_inertia(0.8, 0.045),
                 visuals=[cylinder(0.045, 0.09, rpy=PITCH_90, rgba=JOINT)]))
        add(arm_joint("shoulder_yaw", f"{s}_shoulder_roll_link", f"{s}_upper_arm"),
            Link(f"{s}_upper_arm", 1.8, (0, 0, -UPPER_ARM_LENGTH / 2),
                 cylinder_inertia(1.8, 0.04, UPPER_ARM_LENGTH),
                 visuals=[capsule(0.04, UPPER_ARM_LENGTH - 0.08, (0, 0, -UPPER_ARM_LENGTH / 2))],
                 collisions=[capsule(0.04, UPPER_ARM_LENGTH - 0.10,
                                     (0, 0, -UPPER_ARM_LENGTH / 2))]))
        # Forearm collision: bottom 0.235 m below the elbow = 0.115 m above
        # the palm surface.
        add(arm_joint("elbow", f"{s}_upper_arm", f"{s}_forearm", (0, 0, -UPPER_ARM_LENGTH)),
            Link(f"{s}_forearm", 1.2, (0, 0, -FOREARM_LENGTH / 2),
                 cylinder_inertia(1.2, 0.035, FOREARM_LENGTH),
                 visuals=[capsule(0.035, FOREARM_LENGTH - 0.07, (0, 0, -FOREARM_LENGTH / 2)),
                          sphere(0.045, rgba=JOINT)],
                 collisions=[capsule(0.035, 0.16, (0, 0, -0.12))]))
        add(arm_joint("wrist_yaw", f"{s}_forearm", f"{s}_wrist_yaw_link",
                      (0, 0, -FOREARM_LENGTH)),
            Link(f"{s}_wrist_yaw_link", 0.3, (0, 0, 0), sphere_inertia(0.3, 0.03),
                 visuals=[cylinder(0.03, 0.03, rgba=JOINT)]))
        add(arm_joint("wrist_pitch", f"{s}_wrist_yaw_link", f"{s}_wrist_pitch_link"),
            Link(f"{s}_wrist_pitch_link", 0.3, (0, 0, 0), sphere_inertia(0.3, 0.03),
                 visuals=[cylinder(0.028, 0.07, rpy=ROLL_90, rgba=JOINT)]))
        # Hand body. Collision sphere bottom 0.04 m below the wrist = 0.06 m
        # above the palm surface (spec: >= 0.05 m).
        add(arm_joint("wrist_roll", f"{s}_wrist_pitch_link", f"{s}_wrist_roll_link"),
            Link(f"{s}_wrist_roll_link", 0.5, (0, 0, -0.035),
                 box_inertia(0.5, 0.07, 0.09, 0.07),
                 visuals=[box((0.07, 0.09, 0.07), (0, 0, -0.035), rgba=SKIN)],
                 collisions=[sphere(0.04)]))
        plate_z = PLATE_GAP + PLATE_THICKNESS / 2
        add(Joint(f"{s}_wrist_ft", "fixed", f"{s}_wrist_roll_link", f"{s}_palm",
                  (0, 0, -WRIST_TO_PALM)),
            Link(f"{s}_palm", 0.1, (0, 0, plate_z),
                 box_inertia(0.1, PALM_SIZE[0], PALM_SIZE[1], PLATE_THICKNESS),
                 visuals=[box((PALM_SIZE[0], PALM_SIZE[1], PLATE_THICKNESS),
                              (0, 0, plate_z), rgba=CONTACT)]))

    frames = [("RF_contact", "r_sole"), ("LF_contact", "l_sole"),
              ("RH_contact", "r_palm"), ("LH_contact", "l_palm")]
    return links, joints, frames


# ----------------------------------------------------------------------------
# SDF writer
# ----------------------------------------------------------------------------
HEADER = """\
<?xml version="1.0"?>
<!--
  GENERATED by models/tools/make_model.py; edit that script, not this file.

  77 kg humanoid, 26 actuated revolute joints (12 leg + 14 arm), floating base
  `pelvis`, after Hamze et al. 2022. Frames: x forward, y left, z up at the zero
  configuration (legs straight, arms hanging). Joint axes along +x/+y/+z of the
  parent; half-sitting is about hip_pitch -0.35, knee +0.70, ankle_pitch -0.35.
  Elbow flexion is NEGATIVE (range -2.5..0.05): q < 0 bends the forearm forward.

  F/T sensors are the welds {r,l}_ankle_ft and {r,l}_wrist_ft; each weld frame
  coincides with its child link frame ({s}_sole / {s}_palm), whose origin is the
  centre of the contact surface with z pointing into the limb. The contact
  frames RF/LF/RH/LH_contact coincide with those links. No contact geometry is
  on ankle_roll_link, sole or palm: the rigid hydroelastic patches
  (meshes/*.obj) are registered from Python. The collision geometry here is for
  fall detection only.
-->
"""


def pose_xml(rel, xyz, rpy=(0, 0, 0), indent=4):
    return f'{" " * indent}<pose relative_to="{rel}">{fmt_vec(xyz)} {fmt_vec(rpy)}</pose>\n'


def link_xml(link, parent_joint):
    out = [f'  <link name="{link.name}">\n']
    out.append(pose_xml(parent_joint or "__model__", (0, 0, 0)))
    ixx, iyy, izz = link.inertia
    out.append(
        "    <inertial>\n"
        f"      <pose>{fmt_vec(link.com)} 0 0 0</pose>\n"
        f"      <mass>{fmt(link.mass)}</mass>\n"
        f"      <inertia><ixx>{fmt(ixx)}</ixx><ixy>0</ixy><ixz>0</ixz>"
        f"<iyy>{fmt(iyy)}</iyy><iyz>0</iyz><izz>{fmt(izz)}</izz></inertia>\n"
        "    </inertial>\n"
    )
    for i, (kind, dims, xyz, rpy, rgba) in enumerate(link.visuals):
        suffix = "" if i == 0 else f"_{i}"
        out.append(f'    <visual name="{link.name}_visual{suffix}">\n')
        out.append(f"      <pose>{fmt_vec(xyz)} {fmt_vec(rpy)}</pose>\n")
        out.append(geometry_xml(kind, dims, 6))
        out.append(f"      <material><diffuse>{fmt_vec(rgba)}</diffuse></material>\n")
        out.append("    </visual>\n")
    for i, (kind, dims, xyz, rpy, _rgba) in enumerate(link.collisions):
        suffix = "" if i == 0 else f"_{i}"
        out.append(f'    <collision name="{link.name}_collision{suffix}">\n')
        out.append(f"      <pose>{fmt_vec(xyz)} {fmt_vec(rpy)}</pose>\n")
        out.append(geometry_xml(kind, dims, 6))
        out.append("    </collision>\n")
    out.append("  </link>\n")
    return "".join(out)


def joint_xml(j):
    out = [f'  <joint name="{j.name}" type="{j.kind}">\n']
    out.append(pose_xml(j.parent, j.xyz))
    out.append(f"    <parent>{j.parent}</parent>\n    <child>{j.child}</child>\n")
    if j.kind == "revolute":
        out.append(
            "    <axis>\n"
            f"      <xyz>{fmt_vec(j.axis)}</xyz>\n"
            f"      <limit><lower>{fmt(j.lower)}</lower><upper>{fmt(j.upper)}</upper>"
            f"<effort>{fmt(j.effort)}</effort><velocity>{fmt(VELOCITY_LIMIT)}</velocity>"
            "</limit>\n"
            "    </axis>\n"
        )
    out.append("  </joint>\n")
    return "".join(out)


def build_sdf():
    links, joints, frames = build_model()
    parent_joint = {j.child: j.name for j in joints}
    out = [HEADER, '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n',
           '<model name="humanoid">\n']
    out.append(link_xml(links[0], None))
    for j, link in zip(joints, links[1:], strict=True):
        assert j.child == link.name
        out.append(joint_xml(j))
        out.append(link_xml(link, parent_joint[link.name]))
    out.append("  <!-- Contact frames: origin at the contact-surface centre, z along the\n"
               "       normal from the environment into the limb, x forward. -->\n")
    for name, body in frames:
        out.append(f'  <frame name="{name}" attached_to="{body}">\n'
                   f'    <pose relative_to="{body}">0 0 0 0 0 0</pose>\n'
                   "  </frame>\n")
    out.append("</model>\n</sdf>\n")
    return "".join(out)


# ----------------------------------------------------------------------------
# OBJ patches
# ----------------------------------------------------------------------------
# One mesh per face with its four corner patches: (file stem, face, patch size, cells).
CORNER_MESHES = [
    ("sole_corners_1x1", SOLE_SIZE, 0.02, 1, 1),
    ("palm_corners_1x1", PALM_SIZE, 0.02, 1, 1),
    ("sole_corners_2x2", SOLE_SIZE, 0.02, 2, 2),
    ("palm_corners_2x2", PALM_SIZE, 0.02, 2, 2),
]


def generated_files():
    """Maps relative path -> text for every generated file."""
    files = {"humanoid.sdf": build_sdf()}
    for name, lx, ly, nx, ny in PATCHES:
        files[f"meshes/{name}.obj"] = patch_obj(name, lx, ly, nx, ny)
    for name, face, size, nx, ny in CORNER_MESHES:
        files[f"meshes/{name}.obj"] = corners_obj(name, face, size, nx, ny)
    return files


def write_all(out_dir):
    out_dir = Path(out_dir)
    for rel, text in generated_files().items():
        path = out_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(MODELS_DIR), help="output directory (default: models/)")
    write_all(ap.parse_args().out)


if __name__ == "__main__":
    main()
