"""A model file's text as the project parses it, and what the project reads from it.

A published robot model often carries what a simulation with the project's contacts
cannot take, or does not want: URDF `<mimic>` tags (Drake makes them coupler
constraints, which only a discrete SAP plant takes), `<collision>` elements whose
meshes Drake cannot use for proximity (COLLADA `.dae`: SceneGraph refuses them when the
plant is built; the project's pads are the contact geometry anyway), and joints a
controller has no use for (fingers). `edited_model_text` removes the first two and
makes the third fixed joints, in memory: the file on disk is left as published. It also
removes what Drake's parser would ignore with a warning on every run: a joint's `friction`
attribute (MultibodyPlant has no joint friction; the damping stays) and the transmissions
that are not simple ones or that drive a fixed joint (the plant gets no actuator from them).

`effort_limits` reads each joint's effort limit (URDF `<limit effort>`, SDFormat
`<limit><effort>`): the torque limit of an actuator the project adds on a joint of a
model without transmissions (`record.Robot.add_to`). `link_names` lists the links.
Pure text and ElementTree: no Drake.
"""

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable


def edited_model_text(text: str, *, drop_mimic_tags: bool = False, drop_collisions: bool = False,
                      locked_joints: Iterable[str] = ()) -> str:
    """The model `text` (URDF or SDFormat) without its `<mimic>` tags and `<collision>`
    elements (when asked) and with `locked_joints` made fixed joints at their zero angle
    (their axis, limits, dynamics and mimic tags removed). Raises ValueError for a locked joint the
    model does not have."""
    root = ET.fromstring(text)
    locked = set(locked_joints)
    found = set()
    for parent in root.iter():
        for child in list(parent):
            if (drop_mimic_tags and child.tag == "mimic") or (drop_collisions and child.tag == "collision"):
                parent.remove(child)
    for joint in root.iter("joint"):
        if joint.get("name") in locked:
            found.add(joint.get("name"))
            joint.set("type", "fixed")
            for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
                for child in joint.findall(tag):
                    joint.remove(child)
    if locked - found:
        raise ValueError(f"locked joints not in the model: {sorted(locked - found)}")
    _drop_what_drake_ignores(root)
    return ET.tostring(root, encoding="unicode")


def _drop_what_drake_ignores(root: ET.Element) -> None:
    """Remove the URDF joints' `<dynamics friction>` attributes and the `<transmission>`
    elements Drake skips (a type other than SimpleTransmission, or a fixed joint)."""
    for dynamics in root.iter("dynamics"):
        dynamics.attrib.pop("friction", None)
    fixed = {j.get("name") for j in root.iter("joint") if j.get("type") == "fixed"}
    for transmission in root.findall("transmission"):
        kind = transmission.findtext("type", default=transmission.get("type", "")).strip()
        joint = transmission.find("joint")
        if not kind.endswith("SimpleTransmission") or (joint is not None and joint.get("name") in fixed):
            root.remove(transmission)


def effort_limits(text: str) -> dict[str, float]:
    """{joint name: effort limit} of the model's joints that give one (N·m or N)."""
    out = {}
    for joint in ET.fromstring(text).iter("joint"):
        limit = joint.find("limit")
        if limit is None:
            limit = joint.find("axis/limit")  # SDFormat
        if limit is None:
            continue
        value = limit.get("effort")
        if value is None and limit.find("effort") is not None:
            value = limit.find("effort").text
        if value is not None and math.isfinite(float(value)) and float(value) > 0:
            out[joint.get("name")] = float(value)
    return out


def link_names(text: str) -> tuple[str, ...]:
    """The model's link names, in the file's order (SDFormat or URDF `<link name>`)."""
    return tuple(link.get("name") for link in ET.fromstring(text).iter("link"))
