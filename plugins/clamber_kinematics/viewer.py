"""``clamber view``: one self-contained HTML page showing a plan in 3-D (meshcat's three.js viewer).

The page inlines meshcat's viewer bundle (``meshcat/viewer/dist/main.min.js``,
three.js included) and the scene as msgpack-encoded meshcat commands, so it
works offline from a single file: the surfaces (ground grey, walls blue),
obstacles, the contact sequence as coloured footprints (left foot red, right
foot green, left palm blue, right palm orange; darker for later stances) and,
when the plan has a ``trajectory`` block, the robot's meshes animated along it
(the viewer's *Animations* panel: play, pause, reset, time slider). A plan
without a trajectory shows the contacts only.

The hidden ``#clamber-status`` element reports the number of scene commands
(``data-commands``) and of JavaScript errors so far (``data-errors``, texts in
its content), for headless checks.
"""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from clamber.errors import InputError
from clamber_kinematics.planfile import PlanData

EE_COLOURS = {"left_foot": 0xD62728, "right_foot": 0x2CA02C, "left_hand": 0x1F77B4, "right_hand": 0xFF7F0E}
SURFACE_COLOURS = {"ground": 0xB0B0B0, "wall": 0x9EC3E6, "any": 0xC8B89A}
ROBOT_COLOUR = 0xD8D8D8


def _meshcat() -> Any:
    try:
        import meshcat.commands as commands
        import meshcat.geometry as geometry
        import meshcat.path as mpath
        import umsgpack
    except ImportError as exc:  # pragma: no cover - meshcat ships with placo
        raise InputError(f"clamber view needs the meshcat package ({exc})") from None
    return commands, geometry, mpath, umsgpack


def _shade(colour: int, factor: float) -> int:
    r, g, b = (colour >> 16) & 255, (colour >> 8) & 255, colour & 255
    return (int(r * factor) << 16) | (int(g * factor) << 8) | int(b * factor)


def _pose(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = position
    return matrix


class _Scene:
    """Collects meshcat commands (lowered to dicts) for the page."""

    def __init__(self) -> None:
        self.commands_mod, self.geometry, self.path_mod, self.umsgpack = _meshcat()
        self.commands: list[dict[str, Any]] = []

    def path(self, *parts: str) -> Any:
        return self.path_mod.Path(tuple(parts))

    def add(self, geometry: Any, material: Any, transform: np.ndarray | None, *parts: str) -> None:
        path = self.path(*parts)
        command = self.commands_mod.SetObject(geometry, material, path).lower()
        for entry in command["object"].get("geometries", []):
            if entry.get("type") == "_meshfile":          # the viewer's current name for mesh files
                entry["type"] = "_meshfile_geometry"
        self.commands.append(command)
        if transform is not None:
            self.commands.append(self.commands_mod.SetTransform(transform, path).lower())

    def transform(self, transform: np.ndarray, *parts: str) -> None:
        self.commands.append(self.commands_mod.SetTransform(transform, self.path(*parts)).lower())

    def prop(self, key: str, value: Any, *parts: str) -> None:
        self.commands.append(self.commands_mod.SetProperty(key, value, self.path(*parts)).lower())

    def encoded(self) -> list[str]:
        return [base64.b64encode(self.umsgpack.packb(c)).decode("ascii") for c in self.commands]


def _surfaces(scene: _Scene, data: PlanData) -> None:
    g = scene.geometry
    for surface in data.environment.surfaces:
        n = len(surface.vertices)
        faces = np.array([[0, i, i + 1] for i in range(1, n - 1)], dtype=np.uint32)
        # lift 1 mm along the normal so that footprints drawn 2 mm above stay visible on both sides
        vertices = np.asarray(surface.vertices, dtype=np.float32)
        material = g.MeshLambertMaterial(color=SURFACE_COLOURS.get(surface.kind, 0xC8B89A), opacity=0.85,
                                         transparent=surface.kind == "wall")
        scene.add(g.TriangularMeshGeometry(vertices, faces), material, None, "surfaces", f"surface_{surface.index}")
    for k, box in enumerate(data.environment.obstacles):
        scene.add(g.Box([float(v) for v in box.size]), g.MeshLambertMaterial(color=0x8C564B, opacity=0.9),
                  _pose(box.rotation, box.center), "obstacles", f"obstacle_{k}")
    for mesh in data.environment.mesh_obstacles:   # SPEC §1 extension: the triangles as they are
        scene.add(g.TriangularMeshGeometry(np.asarray(mesh.vertices, dtype=np.float32),
                                           np.asarray(mesh.triangles, dtype=np.uint32)),
                  g.MeshLambertMaterial(color=0x8C564B, opacity=0.9), None, "obstacles",
                  f"mesh_obstacle_{mesh.index}")
    for k, region in enumerate(data.environment.disturbances):   # Ch. VII: CoM regions with pushes
        scene.add(g.Box([float(v) for v in region.size]),
                  g.MeshLambertMaterial(color=0xE67E22, opacity=0.12, transparent=True),
                  _pose(np.eye(3), np.asarray(region.center, dtype=float)), "disturbances", f"region_{k}")


def _footprints(scene: _Scene, data: PlanData) -> int:
    g = scene.geometry
    count = 0
    previous: dict[str, Any] = {}
    total = max(len(data.stances) - 1, 1)
    for i, stance in enumerate(data.stances):
        for contact in stance:
            old = previous.get(contact.end_effector)
            if old is not None and old.key() == contact.key():
                continue
            size = data.robot.end_effectors[contact.end_effector].size
            colour = _shade(EE_COLOURS.get(contact.end_effector, 0x7F7F7F), 1.0 - 0.45 * i / total)
            centre = contact.position + 0.003 * contact.rotation[:, 2]
            scene.add(g.Box([float(size[0]), float(size[1]), 0.004]), g.MeshLambertMaterial(color=colour),
                      _pose(contact.rotation, centre), "contacts", f"stance_{i:03d}_{contact.end_effector}")
            count += 1
        previous = dict(stance.contacts)
    goal = data.environment.goal
    scene.add(g.Sphere(0.03), g.MeshLambertMaterial(color=0xFFD700), _pose(np.eye(3), goal.position), "goal")
    return count


def _geometry_objects(data: PlanData, meshes: str) -> tuple[Any, Any, Any]:
    import pinocchio as pin

    from clamber.model.robot import ros_share_directory
    from clamber_kinematics.model import load_body

    body = load_body(data.robot)
    kind = pin.GeometryType.VISUAL if meshes == "visual" else pin.GeometryType.COLLISION
    geometry = pin.buildGeomFromUrdf(body.model, str(body.urdf), kind,
                                     package_dirs=[str(ros_share_directory()), str(body.urdf.parent)])
    return body, geometry, pin


def _robot(scene: _Scene, data: PlanData, meshes: str, fps: float) -> int:
    """The robot's meshes and their animation along the trajectory; the number of frames shown."""
    trajectory = data.document["trajectory"]
    body, geometry, pin = _geometry_objects(data, meshes)
    names = [str(n) for n in trajectory.get("joint_names", [])]
    if names != body.joint_names:
        raise InputError(f"trajectory.joint_names do not match robot {data.robot.name!r}'s URDF joints")
    q = np.asarray(trajectory.get("q", []), dtype=float)
    if q.ndim != 2 or q.shape[1] != body.model.nq or len(q) == 0:
        raise InputError(f"trajectory.q must be frames of {body.model.nq} numbers (7 base + joints)")
    dt = float(trajectory.get("dt", 0.05))
    step = max(1, int(round(1.0 / (fps * dt))))
    frames = list(range(0, len(q), step))
    if frames[-1] != len(q) - 1:
        frames.append(len(q) - 1)
    g, commands = scene.geometry, scene.commands_mod
    objects = []
    for k, obj in enumerate(geometry.geometryObjects):
        shape = obj.geometry
        kind = type(shape).__name__
        mesh_path = getattr(obj, "meshPath", "")
        if mesh_path and Path(mesh_path).suffix.lower() == ".stl" and Path(mesh_path).is_file():
            mesh = g.StlMeshGeometry.from_file(mesh_path)
            scale = np.asarray(obj.meshScale, dtype=float)
        elif kind == "Cylinder":
            mesh, scale = g.Cylinder(2.0 * shape.halfLength, shape.radius), np.ones(3)
        elif kind == "Box":
            mesh, scale = g.Box([float(v) for v in 2.0 * np.asarray(shape.halfSide)]), np.ones(3)
        elif kind == "Sphere":
            mesh, scale = g.Sphere(shape.radius), np.ones(3)
        else:
            continue
        name = f"{k:02d}_{obj.name}"
        inner = np.diag([*scale, 1.0])
        if kind == "Cylinder":      # three.js cylinders run along y, coal's along z
            inner = inner @ np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=float)
        scene.add(mesh, g.MeshLambertMaterial(color=ROBOT_COLOUR), inner, "robot", name, "mesh")
        objects.append((k, name))
    model, mdata = body.model, body.model.createData()
    gdata = pin.GeometryData(geometry)
    from meshcat.animation import Animation

    animation = Animation(default_framerate=int(round(1.0 / (dt * step))) or 1)
    for index, t in enumerate(frames):
        pin.framesForwardKinematics(model, mdata, q[t])
        pin.updateGeometryPlacements(model, mdata, geometry, gdata)
        with animation.at_frame(scene_visualizer(scene), index) as frame:
            for k, name in objects:
                placement = gdata.oMg[k]
                matrix = _pose(placement.rotation, placement.translation)
                frame["robot"][name].set_transform(matrix)
                if index == 0:
                    scene.transform(matrix, "robot", name)
    if len(frames) > 1:
        scene.commands.append(commands.SetAnimation(animation, play=True, repetitions=1).lower())
    return len(frames)


class _PathHolder:
    """The minimal ``visualizer.path`` that :meth:`meshcat.animation.Animation.at_frame` needs."""

    def __init__(self, path: Any) -> None:
        self.path = path


def scene_visualizer(scene: _Scene) -> _PathHolder:
    return _PathHolder(scene.path())


def _camera(scene: _Scene, data: PlanData) -> None:
    points = np.vstack([s.vertices for s in data.environment.surfaces])
    feet = np.vstack([c.position for st in data.stances for c in st]) if data.stances else points
    centre = np.mean(feet, axis=0)
    centre[2] = float(np.min(points[:, 2])) + 0.6
    span = float(np.ptp(feet[:, :2], axis=0).max()) if len(feet) > 1 else 1.0
    distance = max(2.5, 1.2 * span + 1.5)
    scene.transform(_pose(np.eye(3), centre), "Cameras", "default")
    # the camera sits in the three.js (y-up) frame of /Cameras/default/rotated
    scene.prop("position", [-0.6 * distance, 0.55 * distance, 0.8 * distance],
               "Cameras", "default", "rotated", "<object>")


PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>clamber plan: {title}</title>
<style>
body {{ margin: 0; font-family: sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#legend {{ position: absolute; left: 8px; bottom: 8px; background: rgba(255,255,255,0.85); padding: 6px 10px;
           font-size: 12px; border-radius: 4px; }}
#legend span {{ display: inline-block; width: 10px; height: 10px; margin: 0 4px 0 10px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="clamber-status" data-commands="0" data-errors="0" style="display:none"></div>
<script>
window.clamberErrors = [];
window.addEventListener("error", function (e) {{ window.clamberErrors.push(String(e.message)); }});
(function () {{
  var original = console.error;
  console.error = function () {{
    window.clamberErrors.push(Array.prototype.join.call(arguments, " "));
    return original.apply(console, arguments);
  }};
}})();
</script>
<div id="legend"><b>{title}</b> &mdash; {summary}<br>{legend}</div>
<script>
{bundle}
</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  window.viewer = viewer;
  var commands = {commands};
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) bytes[j] = text.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
  var status = document.getElementById("clamber-status");
  status.setAttribute("data-commands", String(commands.length));
  function report() {{
    status.setAttribute("data-errors", String(window.clamberErrors.length));
    status.textContent = window.clamberErrors.join(" | ");
  }}
  report();
  setInterval(report, 250);
}})();
</script>
</body>
</html>
"""


def build_html(data: PlanData, meshes: str = "collision", fps: float = 20.0) -> tuple[str, str]:
    """The page and a one-line summary of what it shows."""
    import meshcat

    scene = _Scene()
    _surfaces(scene, data)
    footprints = _footprints(scene, data)
    has_trajectory = isinstance(data.document.get("trajectory"), dict) and data.document["trajectory"].get("q")
    if has_trajectory:
        shown = _robot(scene, data, meshes, fps)
        summary = f"{len(data.stances)} stances, robot animated over {shown} frames"
    else:
        summary = f"{len(data.stances)} stances, contacts only (the plan has no trajectory)"
    from clamber_kinematics.viewer_guiding_path import add_guiding_path   # Ch. V's guiding_path block

    guided = add_guiding_path(scene, data.document, data.environment)
    summary += f"; {guided}" if guided else ""
    _camera(scene, data)
    bundle_path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    bundle = bundle_path.read_text(encoding="utf-8")
    legend = "".join(f'<span style="background:#{c:06x}"></span>{html.escape(ee.replace("_", " "))}'
                     for ee, c in EE_COLOURS.items())
    title = html.escape(str(data.environment.name))
    page = PAGE.format(title=title, summary=html.escape(summary), legend=legend, bundle=bundle,
                       commands=json.dumps(scene.encoded()))
    return page, f"{summary}, {footprints} footprints"


def write_viewer(data: PlanData, out: str | Path, meshes: str = "collision", fps: float = 20.0) -> str:
    """Write the page to ``out``; return the summary."""
    page, summary = build_html(data, meshes, fps)
    Path(out).write_text(page, encoding="utf-8")
    return summary


__all__ = ["build_html", "write_viewer"]
