"""Mesh obstacles (issue 14 part 2, SPEC §1 extension): loading, rejection, collisions, validation, pictures."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from clamber.errors import InputError
from clamber.formats.environment import environment_from_document, load_environment
from clamber.model.types import Action, ActionType, Contact, State, Transition
from clamber.validate import load_plan_document, validate_plan

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples" / "formats"
MESH_WALL = EXAMPLES.parent / "environments" / "walk_flat_mesh_wall.yaml"


def box_mesh(extents, center) -> dict:
    """A closed box-shaped mesh obstacle entry (trimesh.creation.box: 8 vertices, 12 triangles)."""
    box = trimesh.creation.box(extents=extents)
    box.apply_translation(center)
    return {"mesh": {"vertices": box.vertices.tolist(), "triangles": box.faces.tolist()}}


@pytest.fixture
def flat() -> dict:
    document = yaml.safe_load((EXAMPLES / "walk_flat_with_wall.yaml").read_text())
    document["surfaces"] = document["surfaces"][:1]
    return document


def test_inline_mesh_loads_next_to_boxes(flat) -> None:
    flat["obstacles"] = [{"center": [2.0, 0.5, 0.1], "size": [0.2, 0.2, 0.2]},
                         box_mesh([0.3, 0.5, 1.0], [0.6, -0.5, 0.5])]
    env = environment_from_document(flat, source="inline.yaml")
    assert len(env.obstacles) == 1 and len(env.mesh_obstacles) == 1      # boxes stay in `obstacles`
    mesh = env.mesh_obstacles[0]
    assert mesh.index == 1 and mesh.vertices.shape == (8, 3) and mesh.triangles.shape == (12, 3)
    assert mesh.closed
    np.testing.assert_allclose(mesh.lower, [0.45, -0.75, 0.0])
    assert env.document["obstacles"] == flat["obstacles"]


def test_file_mesh_loads_relative_and_is_embedded_inline(tmp_path, flat) -> None:
    box = trimesh.creation.box(extents=[0.3, 0.5, 1.0])
    box.apply_translation([0.6, -0.5, 0.5])
    (tmp_path / "meshes").mkdir()
    box.export(tmp_path / "meshes" / "wall.stl")
    flat["obstacles"] = [{"mesh": {"file": "meshes/wall.stl"}}]
    path = tmp_path / "env.yaml"
    path.write_text(yaml.safe_dump(flat))
    env = load_environment(path)
    mesh = env.mesh_obstacles[0]
    assert len(mesh.triangles) == 12 and mesh.closed            # an STL's unshared vertices, still closed
    np.testing.assert_allclose(mesh.upper, [0.75, -0.25, 1.0], atol=1e-6)
    embedded = env.document["obstacles"][0]["mesh"]
    assert set(embedded) == {"vertices", "triangles"}           # a plan embedding the document is self-contained
    again = environment_from_document(json.loads(json.dumps(env.document)), source="plan: environment.document")
    np.testing.assert_allclose(again.mesh_obstacles[0].vertices, mesh.vertices)


def test_old_file_loads_unchanged() -> None:
    env = load_environment(EXAMPLES / "walk_flat_with_wall.yaml")
    assert env.mesh_obstacles == () and env.obstacles == ()
    assert env.document == yaml.safe_load((EXAMPLES / "walk_flat_with_wall.yaml").read_text())


GOOD = box_mesh([0.2, 0.2, 0.2], [1.0, 0.5, 0.1])["mesh"]
BAD_MESHES = [
    ({"vertices": [], "triangles": []}, "obstacles[0].mesh.vertices must be a non-empty list"),
    ({"vertices": GOOD["vertices"], "triangles": []}, "obstacles[0].mesh.triangles must be a non-empty list"),
    ({"vertices": GOOD["vertices"], "triangles": [[0, 1, 8]]}, "obstacles[0].mesh.triangles[0] = [0, 1, 8]: "
                                                                "vertex index out of range"),
    ({"vertices": GOOD["vertices"], "triangles": [[0, 1, -1]]}, "obstacles[0].mesh.triangles[0] = [0, 1, -1]"),
    ({"vertices": GOOD["vertices"], "triangles": [[0, 1, 1.5]]}, "obstacles[0].mesh.triangles[0] must be a list "
                                                                  "of 3 integer"),
    ({"vertices": [[0, 0, 0], [1, 0, float("nan")], [0, 1, 0]], "triangles": [[0, 1, 2]]},
     "obstacles[0].mesh.vertices[1] is not finite"),
    ({"vertices": [[0, 0, 0], [1, 0, float("inf")], [0, 1, 0]], "triangles": [[0, 1, 2]]},
     "obstacles[0].mesh.vertices[1] is not finite"),
    ({"vertices": [[0, 0, 0], [1, 0], [0, 1, 0]], "triangles": [[0, 1, 2]]},
     "obstacles[0].mesh.vertices[1] must be a list of 3 numbers"),
    ({"vertices": [[0, 0, 0], [1, 0, 0], [2, 0, 0]], "triangles": [[0, 1, 2]]},
     "obstacles[0].mesh.triangles[0] = [0, 1, 2] is degenerate"),
    ({"vertices": GOOD["vertices"], "triangles": [[0, 0, 1]]}, "obstacles[0].mesh.triangles[0] = [0, 0, 1] is "
                                                                "degenerate"),
    ({"vertices": GOOD["vertices"]}, "obstacles[0].mesh: give either 'file' or both 'vertices' and 'triangles'"),
    ({**GOOD, "colour": "red"}, "obstacles[0].mesh: unknown field(s) ['colour']"),
    ({"file": "missing.stl"}, "obstacles[0].mesh.file: cannot read mesh file"),
    ({"file": 3}, "obstacles[0].mesh.file must be a file path"),
    ("box.stl", "obstacles[0].mesh must be a mapping"),
]


@pytest.mark.parametrize("mesh, message", BAD_MESHES)
def test_bad_mesh_is_one_line_naming_file_and_field(tmp_path, flat, capsys, mesh, message) -> None:
    from clamber.app.cli import main

    flat["obstacles"] = [{"mesh": mesh}]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(flat))
    with pytest.raises(InputError) as error:
        load_environment(path)
    assert message in str(error.value) and str(path) in str(error.value)
    assert main(["validate", str(EXAMPLES / "walk_flat.plan.json"), f"env={path}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("clamber: error: ") and "\n" not in err and message in err


def test_unreadable_and_empty_mesh_files(tmp_path, flat) -> None:
    (tmp_path / "garbage.stl").write_bytes(b"solid x\nfacet normal nonsense\n")
    (tmp_path / "empty.obj").write_text("# nothing\n")
    for name in ("garbage.stl", "empty.obj"):
        flat["obstacles"] = [{"mesh": {"file": name}}]
        path = tmp_path / "env.yaml"
        path.write_text(yaml.safe_dump(flat))
        with pytest.raises(InputError, match=r"obstacles\[0\]\.mesh\.file: .*(cannot read|no triangles)"):
            load_environment(path)


def test_a_box_beside_a_mesh_obstacle_key_is_rejected(flat) -> None:
    flat["obstacles"] = [{**box_mesh([0.2, 0.2, 0.2], [1.0, 0.5, 0.1]), "size": [1, 1, 1]}]
    with pytest.raises(InputError, match=r"obstacles\[0\]: unknown field\(s\) \['size'\]"):
        environment_from_document(flat)


# --------------------------------------------------------------------------- the planner's collision checker


def test_planner_checker_rejects_a_foot_in_a_mesh_box(flat) -> None:
    from clamber.builtin.quasistatic.checker import QuasiStatic
    from clamber.interfaces import PlanningContext
    from clamber.model.robot import load_robot

    flat["obstacles"] = [box_mesh([0.4, 0.4, 0.3], [0.3, 0.1, 0.15])]       # on the floor, over x 0.1..0.5
    env = environment_from_document(flat)
    checker = QuasiStatic(QuasiStatic.Config(), PlanningContext(env, load_robot("talos"), 0))
    start = State(env.start)

    def step(x: float, y: float) -> Transition:
        contact = Contact.from_quaternion("left_foot", [x, y, 0.0], [0, 0, 0, 1], 0)
        return Transition(start, Action("left_foot", ActionType.MOVE),
                          State(env.start.replace(contact), last_moved="left_foot"))

    # inside the box (its triangles untouched: the closed mesh is solid), through its side, and clear of it
    verdicts = checker.reject([step(0.3, 0.1), step(0.1, 0.1), step(-0.15, 0.2)])
    assert verdicts == ["collision", "collision", None]
    clear = QuasiStatic(QuasiStatic.Config(), PlanningContext(environment_from_document({**flat, "obstacles": []}),
                                                              load_robot("talos"), 0))
    assert clear.reject([step(0.3, 0.1)]) == [None]               # the mesh, not the step, is the reason


@pytest.fixture(scope="module")
def mesh_wall_plan(tmp_path_factory) -> tuple[int, dict]:
    """The builtin planner's first plan (seed 0: determinate) on docs/examples/environments/walk_flat_mesh_wall.yaml."""
    from clamber.app.cli import compose, run_plan

    out = tmp_path_factory.mktemp("mesh_wall") / "plan.json"
    cfg, registry = compose([f"env={MESH_WALL}", f"out={out}", "plot=null", "time_limit=20",
                             "search.stop_at_first=true", "progress=false"])
    code, _ = run_plan(cfg, registry)
    return code, json.loads(out.read_text())


def test_plan_goes_around_a_mesh_wall(mesh_wall_plan) -> None:
    """A 0.3 m thick, 1 m tall closed mesh wall stands across y in [-1, 0.3] between start and goal (the
    ground spans y in [-1, 1]): the plan walks around the wall's end, validates, and no foot touches it."""
    code, written = mesh_wall_plan
    assert code == 0 and written["status"] == "success"
    report = validate_plan(written, load_environment(MESH_WALL))
    assert report.ok, report.summary()
    feet = np.array([c["position"] for s in written["stances"] for c in s["contacts"].values()])
    beside = feet[(feet[:, 0] > 0.45) & (feet[:, 0] < 0.75)]      # the wall spans x in [0.45, 0.75]
    assert len(beside) and np.all(beside[:, 1] > 0.3)           # past the wall only beyond its end (y > 0.3)
    assert set(written["environment"]["document"]["obstacles"][0]["mesh"]) == {"vertices", "triangles"}


def test_whole_body_collision_sees_the_mesh() -> None:
    """The kinematics plugin's environment test (coal BVH of the triangles): the robot in its reference
    posture standing in the mesh wall collides; beside it, or with the wall removed, it does not."""
    from clamber.model.robot import load_robot
    from clamber_kinematics.collision import CollisionScene
    from clamber_kinematics.model import load_body

    env = load_environment(MESH_WALL)
    bare = environment_from_document({**env.document, "obstacles": []})
    body = load_body(load_robot("talos"))
    q = body.reference.copy()
    q[:2] = [0.6, -0.3]                                           # the base inside the wall
    assert CollisionScene(body, env).env_collides(q) and not CollisionScene(body, bare).env_collides(q)
    q[:2] = [0.0, -0.3]
    assert not CollisionScene(body, env).env_collides(q)


def test_open_mesh_is_its_triangles_only(flat) -> None:
    """An open mesh (a 1 m square sheet of two triangles, 0.5 m up) bounds no solid: a box under it is free,
    a box through it collides; a closed mesh's inside collides (ray-parity containment)."""
    from clamber.model.collision import CollisionWorld

    flat["obstacles"] = [{"mesh": {"vertices": [[0, -0.5, 0.5], [1, -0.5, 0.5], [1, 0.5, 0.5], [0, 0.5, 0.5]],
                                   "triangles": [[0, 1, 2], [0, 2, 3]]}}]
    env = environment_from_document(flat)
    assert not env.mesh_obstacles[0].closed
    world = CollisionWorld(env)
    sizes, rotations = np.tile([0.2, 0.2, 0.2], (2, 1)), np.tile(np.eye(3), (2, 1, 1))
    assert world.boxes_collide(sizes, rotations, [[0.5, 0, 0.2], [0.5, 0, 0.45]], [0, 0]).tolist() == [False, True]
    flat["obstacles"] = [box_mesh([1.0, 1.0, 1.0], [0.5, 0.0, 0.6])]
    world = CollisionWorld(environment_from_document(flat))
    assert world.boxes_collide(sizes, rotations, [[0.5, 0, 0.6], [0.5, 0, 1.3]], [0, 0]).tolist() == [True, False]


# --------------------------------------------------------------------------- clamber validate


def test_validate_rejects_a_hand_edited_step_into_the_mesh(tmp_path, capsys) -> None:
    from clamber.app.cli import main

    plan = load_plan_document(EXAMPLES / "walk_flat.plan.json")
    plan["environment"]["document"]["obstacles"] = [box_mesh([0.3, 0.3, 0.5], [0.5, -0.6, 0.25])]
    clean = validate_plan(copy.deepcopy(plan))
    assert not [v for v in clean.violations if v.check == "collision"]
    plan["stances"][2]["contacts"]["right_foot"]["position"] = [0.5, -0.6, 0.0]   # into the mesh box
    report = validate_plan(plan)
    hits = [v for v in report.violations if v.check == "collision"]
    assert [(v.stance, v.end_effector) for v in hits] == [(2, "right_foot")]
    assert "mesh obstacle obstacles[0]" in hits[0].message
    path = tmp_path / "edited.plan.json"
    path.write_text(json.dumps(plan))
    assert main(["validate", str(path)]) == 1
    assert "mesh obstacle obstacles[0]" in capsys.readouterr().out


# --------------------------------------------------------------------------- pictures


def test_plot_draws_the_mesh(tmp_path) -> None:
    from matplotlib.image import imread

    from clamber.app.plot import plot_environment

    env = load_environment(MESH_WALL)
    with_mesh = plot_environment(env, tmp_path / "mesh.png")
    without = plot_environment(environment_from_document({**env.document, "obstacles": []}), tmp_path / "no.png")
    assert with_mesh.stat().st_size > 0
    a, b = imread(str(with_mesh))[..., :3], imread(str(without))[..., :3]
    dark = (a.max(axis=-1) < 0.5).sum() - (b.max(axis=-1) < 0.5).sum()
    assert dark > 5000                                             # the wall's dark obstacle faces are drawn


def test_viewer_page_holds_the_mesh_triangles(tmp_path, mesh_wall_plan) -> None:
    import base64
    import re

    import umsgpack

    from clamber.app.cli import main

    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(mesh_wall_plan[1]))
    page = tmp_path / "plan.html"
    assert main(["view", str(plan), f"out={page}"]) == 0
    commands = [umsgpack.unpackb(base64.b64decode(m))
                for m in re.findall(r'"([A-Za-z0-9+/]{40,}={0,2})"', page.read_text())]
    meshes = [c for c in commands if str(c.get("path", "")).endswith("/obstacles/mesh_obstacle_0")]
    assert len(meshes) == 1
    index = meshes[0]["object"]["geometries"][0]["data"]["index"]["array"]
    assert len(index.data) == 12 * 3 * 4                        # the wall's 12 triangles (uint32 indices)
