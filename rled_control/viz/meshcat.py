"""Record a :class:`~rled_control.viz.animation.Playback` as meshcat commands, and as HTML.

The scene is built once, as the list of binary commands a meshcat viewer understands
(``set_object``, ``set_transform``, ``set_property``, ``set_animation``, each msgpack-encoded
exactly as meshcat-python sends them). The same recording is then either embedded in a
self-contained HTML page (:func:`html_document`) or forwarded to a live meshcat server
(:mod:`rled_control.viz.live`). Recording needs no server: a :class:`SceneRecorder` stands in
for meshcat's ``ViewerWindow``, so Pinocchio's own ``MeshcatVisualizer`` loads the robot's
visual meshes into it unchanged.

Scene layout (meshcat paths):

- ``/meshcat/robot/visuals/<geometry>``: the arm's visual geometry, animated (position and
  orientation per frame; mesh scales stay as loaded);
- ``/meshcat/markers/target``: the target X_d (yellow);
- ``/meshcat/markers/tip``: the true tip h(q) (blue);
- ``/meshcat/markers/believed_tip``: the tip the controller believes in, h(q, θ̂_J) (magenta);
- ``/meshcat/trails/tip/<k>``, ``/meshcat/trails/believed_tip/<k>``: the two paths, cut in
  consecutive pieces that appear (animated ``visible``) when the tip has passed them, so each
  path is drawn as it goes;
- ``/meshcat/planned_path/...``: with a planned joint path, the ghost arm moving along it and
  the planned tip path (:mod:`rled_control.viz.planned_path`).

Everything under ``/meshcat`` (and the grid and axes) is shifted so that the centre of the
motion sits at the origin the viewer's camera orbits around; the camera looks at a planar task
(two task axes) face-on, slightly tilted, and at a spatial one from above and aside.
"""

from __future__ import annotations

import base64
import json
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin
import umsgpack
from numpy.typing import NDArray

with warnings.catch_warnings():  # meshcat 0.3.2 imports a pyzmq module deprecated since 17
    warnings.filterwarnings("ignore", "zmq.eventloop.ioloop", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation, AnimationClip, AnimationTrack
    from meshcat.path import Path as MeshcatPath

from rled_control.viz.animation import Playback
from rled_control.viz.planned_path import GHOST_COLOR, record_planned_path
from rled_control.viz.viewer_patch import patched_viewer_js

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.viz.planned_path import PlannedPathFrames

Array = NDArray[np.float64]

#: Marker colours (0xRRGGBB), also used by the page's legend.
TARGET_COLOR = 0xFFD21F
TIP_COLOR = 0x1F4FE0
BELIEVED_TIP_COLOR = 0xE020C0

#: Upper bound on the pieces each path is cut into (each piece is one scene node).
MAX_TRAIL_PIECES = 100

#: Vertical field of view of the camera [deg] (meshcat's default, 75°, distorts close-ups).
CAMERA_FOV = 40.0

#: meshcat path of the robot's visuals, relative to the visualizer root ``/meshcat``.
ROBOT_NODE = "robot"


class RecordedCommand(NamedTuple):
    """One meshcat command: its type, scene path and msgpack-encoded body."""

    type: str
    path: str
    data: bytes


class SceneRecorder:
    """A stand-in for meshcat's ``ViewerWindow`` that keeps the commands instead of sending.

    ``meshcat.Visualizer(window=SceneRecorder())`` behaves as a visualizer whose every command
    is appended to :attr:`commands`, encoded as meshcat-python would put it on the wire.
    """

    def __init__(self) -> None:
        self._commands: list[RecordedCommand] = []

    def send(self, command: Any) -> None:
        """Record a meshcat command object (anything with ``lower()``)."""
        body = command.lower()
        self._commands.append(RecordedCommand(body["type"], body["path"], umsgpack.packb(body)))

    @property
    def commands(self) -> tuple[RecordedCommand, ...]:
        """The commands recorded so far, in order."""
        return tuple(self._commands)


@dataclass(frozen=True)
class SceneRecording:
    """A recorded scene: the commands that build and animate it, in order.

    Attributes:
        commands: the meshcat commands; the ``set_animation`` one comes last.
        duration: length of the animation [s] (simulated horizon / speed).
        title: a one-line description (robot, horizon, speed) for page titles.
        planned_path: whether the scene draws a planned path (the legend names it).
    """

    commands: tuple[RecordedCommand, ...]
    duration: float
    title: str
    planned_path: bool = False


@dataclass(frozen=True)
class _View:
    center: Array  # (3,) centre of the motion, base frame [m]
    radius: float  # [m] radius of a sphere holding the motion
    camera_offset: Array  # (3,) camera position relative to the centre, base frame [m]
    planar_axis: int | None  # axis the camera looks along for a planar task


def _view(arm: ArmModel, points: Array) -> _View:
    """Where to put the camera to see ``points`` (K, 3) whole."""
    lower, upper = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lower + upper)
    radius = max(0.5 * float(np.linalg.norm(upper - lower)), 0.15) * 1.15
    axes = set(arm.task_axis_indices)
    unit = np.eye(3)
    planar_axis: int | None = None
    if len(axes) == 2:
        (planar_axis,) = set(range(3)) - axes
        # Face-on, tilted a little so that the image's "up" is well defined (three.js keeps
        # the world z axis up): xy seen from +z with +y up, xz from -y and yz from +x with +z up.
        direction = {
            2: unit[2] - 0.3 * unit[1],
            1: -unit[1] + 0.3 * unit[2],
            0: unit[0] + 0.3 * unit[2],
        }[planar_axis]
    else:
        direction = np.array([1.0, 0.8, 0.65])
    # A vertical field of view φ holds a sphere of radius r at distance r / sin(φ/2).
    distance = radius / math.sin(math.radians(CAMERA_FOV / 2.0))
    offset = direction / np.linalg.norm(direction) * distance
    return _View(center=center, radius=radius, camera_offset=offset, planar_axis=planar_axis)


def skeleton_model(arm: ArmModel) -> Any:
    """A stick figure of the chain, for URDFs without visual geometry.

    One grey cylinder from each moving joint's origin to the next one's (and to the tip), and
    a dark sphere at each joint, attached to the joints so they move with them.
    """
    import coal

    model = arm.pinocchio_model
    segments: list[tuple[int, Array]] = [
        (int(model.parents[j]), np.array(model.jointPlacements[j].translation))
        for j in range(1, model.njoints)
    ]
    tip = model.frames[arm.tip_frame_id]
    segments.append((int(tip.parentJoint), np.array(tip.placement.translation)))
    total = sum(float(np.linalg.norm(offset)) for _, offset in segments)
    radius = max(0.02 * total, 0.005)
    geometry = pin.GeometryModel()
    grey, dark = np.array([0.6, 0.6, 0.65, 1.0]), np.array([0.15, 0.15, 0.15, 1.0])
    for index, (joint, offset) in enumerate(segments):
        length = float(np.linalg.norm(offset))
        if length < 1e-6:
            continue
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), offset / length)
        placement = pin.SE3(rotation.toRotationMatrix(), offset / 2.0)
        link = pin.GeometryObject(
            f"skeleton_link_{index}", joint, placement, coal.Cylinder(radius, length)
        )
        link.meshColor = grey
        geometry.addGeometryObject(link)
    for joint in range(1, model.njoints):
        sphere = pin.GeometryObject(
            f"skeleton_joint_{joint}", joint, pin.SE3.Identity(), coal.Sphere(1.6 * radius)
        )
        sphere.meshColor = dark
        geometry.addGeometryObject(sphere)
    return geometry


def _grid_cell(radius: float) -> float:
    """A round grid spacing [m], about a tenth of the motion's radius."""
    exponent = math.floor(math.log10(radius / 10.0))
    for mantissa in (1.0, 2.0, 5.0, 10.0):
        if mantissa * 10.0**exponent >= radius / 10.0:
            return mantissa * 10.0**exponent
    return 10.0 ** (exponent + 1)


def _translation(vector: Array) -> Array:
    matrix = np.eye(4)
    matrix[:3, 3] = vector
    return matrix


def _floats(values: Sequence[float] | Array) -> list[float]:
    return [float(v) for v in values]


class _Marker(mg.Mesh):
    """A sphere drawn over the robot (no depth test), transparent, in a given draw order.

    ``renderOrder`` goes in the object's JSON (meshcat's ``set_property`` lower-cases names).
    """

    def __init__(self, color: int, radius: float, opacity: float, order: int) -> None:
        material = mg.MeshLambertMaterial(
            color=color, opacity=opacity, transparent=True, depthTest=False
        )
        super().__init__(mg.Sphere(radius), material)
        self.order = order

    def lower(self) -> dict[str, Any]:
        data: dict[str, Any] = super().lower()
        data["object"]["renderOrder"] = self.order
        return data


def _trail_pieces(n_frames: int) -> list[tuple[int, int]]:
    """Index ranges [i0, i1] (inclusive, consecutive ones share an end) covering 0..K-1."""
    if n_frames < 2:
        return []
    n_pieces = min(MAX_TRAIL_PIECES, n_frames - 1)
    bounds = np.unique(np.round(np.linspace(0, n_frames - 1, n_pieces + 1)).astype(int))
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _visibility_clip(reveal: float, duration: float, fps: float) -> AnimationClip:
    """A clip over [0, duration] that keeps an object hidden until ``reveal`` [s]."""
    times = [0.0, reveal * fps, duration * fps]
    values = [False, True, True]
    if reveal <= 0.0:
        times, values = [0.0, duration * fps], [True, True]
    elif reveal >= duration:
        times, values = [0.0, duration * fps], [False, True]
    track = AnimationTrack("visible", "boolean", frames=times, values=values)
    return AnimationClip(tracks={"visible": track}, fps=fps)


def _pose_clip(positions: Array, quaternions: Array | None, frames: Array, fps: float) -> Any:
    tracks = {
        "position": AnimationTrack(
            "position", "vector3", frames=_floats(frames), values=[_floats(p) for p in positions]
        )
    }
    if quaternions is not None:
        tracks["quaternion"] = AnimationTrack(
            "quaternion",
            "quaternion",
            frames=_floats(frames),
            values=[_floats(qt) for qt in quaternions],
        )
    return AnimationClip(tracks=tracks, fps=fps)


def record_scene(
    arm: ArmModel,
    playback: Playback,
    title: str = "rled-control playback",
    *,
    planned_path: PlannedPathFrames | None = None,
) -> SceneRecording:
    """Record the robot, markers, paths, camera and animation of ``playback``.

    Args:
        arm: the arm (its visual model gives the meshes; primitives-only URDFs work too, and
            a URDF without any visual is drawn as a stick figure, see :func:`skeleton_model`).
        playback: the sampled frames (:func:`rled_control.viz.animation.sample_playback`).
        title: a one-line description kept with the recording.
        planned_path: the planned joint path at the playback's frames, drawn as a ghost arm
            and a tip path (:mod:`.planned_path`); ``None`` (default): the scene is exactly
            the one without.

    A DAE mesh's texture images are embedded only from the URDF's own folders, and only as
    images; other references are dropped with a warning (see :mod:`.mesh_resources`).

    Raises:
        MeshNotFoundError: a visual mesh of the URDF cannot be resolved.
    """
    from rled_control.viz.mesh_resources import FilteredMeshcatVisualizer, TextureFolders

    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    visual_model = arm.visual_model()
    if len(visual_model.geometryObjects) == 0:
        visual_model = skeleton_model(arm)
    robot = FilteredMeshcatVisualizer(
        arm.pinocchio_model, None, visual_model, texture_folders=TextureFolders.of_arm(arm)
    )
    robot.initViewer(viewer=vis)
    robot.loadViewerModel(rootNodeName=ROBOT_NODE)
    robot.display(arm.to_pinocchio(playback.q[0]))

    # Visual placements at every frame.
    model, data = robot.model, robot.data
    visual_data = robot.visual_data
    n_geoms = len(visual_model.geometryObjects)
    positions = np.empty((playback.n_frames, n_geoms, 3))
    quaternions = np.empty((playback.n_frames, n_geoms, 4))
    for k, q in enumerate(playback.q):
        pin.forwardKinematics(model, data, arm.to_pinocchio(q))
        pin.updateGeometryPlacements(model, data, visual_model, visual_data)
        for g in range(n_geoms):
            placement = visual_data.oMg[g]
            positions[k, g] = placement.translation
            quaternions[k, g] = pin.Quaternion(placement.rotation).coeffs()  # x, y, z, w

    points = np.vstack(
        [positions.reshape(-1, 3), playback.tip, playback.believed_tip, playback.target[None]]
    )
    ghost_clips: dict[MeshcatPath, AnimationClip] = {}
    if planned_path is not None:
        ghost_clips, ghost_points = record_planned_path(
            vis, arm, visual_model, planned_path, playback
        )
        points = np.vstack([points, ghost_points])
    view = _view(arm, points)
    frames = playback.frame_time * playback.fps
    fps, duration = playback.fps, playback.duration

    # Markers and paths.
    r = view.radius
    for order, (name, color, size, opacity, position) in enumerate(
        (
            ("target", TARGET_COLOR, 0.045, 0.6, playback.target),
            ("believed_tip", BELIEVED_TIP_COLOR, 0.032, 0.85, playback.believed_tip[0]),
            ("tip", TIP_COLOR, 0.022, 0.9, playback.tip[0]),
        )
    ):
        marker = vis[f"markers/{name}"]
        marker.set_object(_Marker(color, size * r, opacity, order=order + 1))  # last on top
        marker.set_transform(_translation(position))
    clips: dict[MeshcatPath, AnimationClip] = {}
    animated = playback.n_frames >= 2
    for name, path, color in (
        ("tip", playback.tip, TIP_COLOR),
        ("believed_tip", playback.believed_tip, BELIEVED_TIP_COLOR),
    ):
        for index, (i0, i1) in enumerate(_trail_pieces(playback.n_frames)):
            node = vis[f"trails/{name}/{index:03d}"]
            segment = np.ascontiguousarray(path[i0 : i1 + 1].T, dtype=np.float32)
            node.set_object(mg.Line(mg.PointsGeometry(segment), mg.LineBasicMaterial(color=color)))
            if animated:
                clips[node.path] = _visibility_clip(float(playback.frame_time[i1]), duration, fps)
    if animated:
        for g, geometry in enumerate(visual_model.geometryObjects):
            node_path = vis[robot.getViewerNodeName(geometry, pin.GeometryType.VISUAL)].path
            clips[node_path] = _pose_clip(positions[:, g], quaternions[:, g], frames, fps)
        clips[vis["markers/tip"].path] = _pose_clip(playback.tip, None, frames, fps)
        clips[vis["markers/believed_tip"].path] = _pose_clip(
            playback.believed_tip, None, frames, fps
        )
        clips.update(ghost_clips)

    # Centre the motion on the origin the camera orbits around; aim the camera.
    shift = _translation(-view.center)
    vis.set_transform(shift)
    grid = _translation(-view.center)
    if view.planar_axis == 2:  # the grid lies in the xy plane: put it behind the arm
        grid[2, 3] -= 0.1 * r
    cell = _grid_cell(r)
    grid[:3, :3] *= cell / 0.5  # meshcat's grid: 40 cells of 0.5 m
    vis["/Grid"].set_transform(grid)
    vis["/Axes"].set_transform(shift)
    camera = vis["/Cameras/default/rotated/<object>"]
    x, y, z = view.camera_offset
    camera.set_property("position", [x, z, -y])  # three.js: y up
    camera.set_property("fov", CAMERA_FOV)

    if animated:
        vis.set_animation(Animation(clips=clips, default_framerate=fps), play=True, repetitions=1)
    return SceneRecording(
        commands=recorder.commands,
        duration=duration,
        title=title,
        planned_path=planned_path is not None,
    )


_PAGE_STYLE = """
body { margin: 0; font-family: sans-serif; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#rled-legend { position: absolute; left: 8px; bottom: 8px; padding: 6px 10px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; font-size: 13px; line-height: 1.5; }
#rled-legend .dot { display: inline-block; width: 10px; height: 10px; border-radius: 50%;
  margin-right: 6px; vertical-align: middle; }
"""


def _legend(title: str, planned_path: bool = False) -> str:
    def entry(color: int, text: str) -> str:
        return f'<div><span class="dot" style="background:#{color:06x}"></span>{text}</div>'

    return (
        '<div id="rled-legend">'
        f"<div><b>{_escape(title)}</b></div>"
        + entry(TARGET_COLOR, "target X<sub>d</sub>")
        + entry(TIP_COLOR, "true tip h(q) and its path")
        + entry(BELIEVED_TIP_COLOR, "believed tip h(q, &theta;&#770;<sub>J</sub>) and its path")
        + (
            entry(GHOST_COLOR, "planned path q<sub>p</sub>(t): ghost arm, tip path")
            if planned_path
            else ""
        )
        + "</div>"
    )


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def html_document(
    recording: SceneRecording | None, *, title: str | None = None, connect: bool = False
) -> str:
    """A self-contained page: the patched viewer, the recorded commands, a legend.

    The page loads nothing from the network: the viewer's JavaScript is inlined and the
    commands are embedded as base64 and decoded synchronously, in order, on load. The
    animation's play/pause/reset/time controls are meshcat's own (panel "Animations").

    Args:
        recording: the scene; ``None`` for an empty viewer (the live page).
        title: the page title and legend heading (default: the recording's title).
        connect: also connect to the meshcat server the page was served from (live mode).

    Raises:
        ViewerPatchError: the bundled viewer cannot be patched (see :mod:`viewer_patch`).
    """
    viewer_js = patched_viewer_js()
    if "</script" in viewer_js.lower():  # would end the inline script early
        raise ValueError("the meshcat viewer bundle contains '</script'; cannot inline it")
    commands = recording.commands if recording is not None else ()
    heading = title or (recording.title if recording is not None else "rled-control")
    encoded = json.dumps([base64.b64encode(c.data).decode("ascii") for c in commands])
    connect_js = (
        "try { viewer.connect(); } catch (e) { console.warn('no meshcat server:', e); }"
        if connect
        else ""
    )
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{_escape(heading)}</title>
<style>{_PAGE_STYLE}</style>
</head>
<body>
<div id="meshcat-pane"></div>
{_legend(heading, recording is not None and recording.planned_path)}
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {encoded};
  for (var i = 0; i < commands.length; i++) {{
    var bytes = Uint8Array.from(atob(commands[i]), function (c) {{ return c.charCodeAt(0); }});
    viewer.handle_command_bytearray(bytes);
  }}
  viewer.gui.open();
  viewer.gui.__folders["Scene"].close();
  viewer.gui.domElement.style.top = "auto";  // controls bottom right, out of the view's centre
  viewer.gui.domElement.style.bottom = "0";
  {connect_js}
}})();
</script>
</body>
</html>
"""
