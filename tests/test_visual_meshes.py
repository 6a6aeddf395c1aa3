"""STL visual meshes as OBJ files (`robot.visual_meshes`): Drake's Meshcat draws no STL, so
the replay of G1 and TALOS would show no robot. A model's STL visuals are rewritten to OBJ
files of the same triangles, made once per content; collisions are left alone; the G1 and
TALOS plants then have no STL illustration geometry."""

from pathlib import Path

import numpy as np
import pytest
import trimesh
from pydrake.geometry import Role, SceneGraph
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from bfc_drake.robot import visual_meshes
from bfc_drake.robot.presets import load_preset

MESH_FORMATS_MESHCAT_DRAWS = (".obj", ".gltf", ".dae")


def _urdf(visual: str, collision: str | None = None) -> str:
    mesh = f'<geometry><mesh filename="{collision}"/></geometry>'
    collision = f"<collision>{mesh}</collision>" if collision else ""
    return f"""<robot name="r"><link name="a">
      <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
      <visual><geometry><mesh filename="{visual}"/></geometry></visual>{collision}
    </link></robot>"""


@pytest.fixture
def box_stl(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("BFC_DRAKE_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "model" / "box.STL"
    path.parent.mkdir()
    trimesh.creation.box(extents=(0.1, 0.2, 0.3)).export(path, file_type="stl")
    return path


def test_stl_visual_becomes_an_obj_of_the_same_triangles(box_stl):
    text = _urdf("box.STL", "box.STL")
    assert visual_meshes.has_stl_visuals(text)
    edited = visual_meshes.obj_visuals(text, lambda uri: box_stl.parent / uri)
    assert not visual_meshes.has_stl_visuals(edited)
    obj_uri = edited.split('<visual><geometry><mesh filename="', 1)[1].split('"', 1)[0]
    assert obj_uri.startswith("file://") and obj_uri.endswith(".obj")
    assert '<collision><geometry><mesh filename="box.STL"' in edited  # collisions as they were
    obj = Path(obj_uri.removeprefix("file://"))
    made, source = trimesh.load(obj, force="mesh"), trimesh.load(box_stl, force="mesh")
    assert len(made.faces) == len(source.faces) == 12
    np.testing.assert_allclose(made.bounds, source.bounds, atol=1e-9)
    # Made once: a second model with the same STL finds the file.
    stamp = obj.stat().st_mtime_ns
    assert visual_meshes.obj_visuals(text, lambda uri: box_stl.parent / uri) == edited
    assert obj.stat().st_mtime_ns == stamp


def test_a_model_without_stl_visuals_is_unchanged(box_stl):
    text = _urdf("box.obj", "box.STL")  # an STL collision only
    assert not visual_meshes.has_stl_visuals(text)
    assert visual_meshes.obj_visuals(text, lambda uri: box_stl.parent / uri) == text


def test_drake_parses_the_edited_model_with_an_obj_illustration(box_stl):
    edited = visual_meshes.obj_visuals(_urdf("box.STL"), lambda uri: box_stl.parent / uri)
    plant, scene_graph = MultibodyPlant(0.0), SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    Parser(plant).AddModelsFromString(edited, "urdf")
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    (geometry,) = inspector.GetAllGeometryIds(Role.kIllustration)
    assert inspector.GetShape(geometry).extension() == ".obj"


@pytest.mark.parametrize("preset", ["g1", "talos"])
def test_preset_plants_have_no_stl_illustration(preset):
    """G1's and TALOS's visuals are STL in `example-robot-data`; their plants' illustration
    meshes are all of a format Meshcat draws, and there are many (the robot is drawn)."""
    robot = load_preset(preset)
    assert visual_meshes.has_stl_visuals(robot.model_path().read_text())
    plant, scene_graph = MultibodyPlant(0.001), SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    robot.add_to(plant)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    meshes = [inspector.GetShape(g) for g in inspector.GetAllGeometryIds(Role.kIllustration)
              if hasattr(inspector.GetShape(g), "extension")]
    assert len(meshes) >= 20
    assert {m.extension() for m in meshes} <= set(MESH_FORMATS_MESHCAT_DRAWS)
