r"""The planned joint path in the playback: a ghost arm moving along it, and its tip path.

A run whose controller follows a path planned before the run
(:class:`~rled_control.controllers.parts.reference_path.JointTrajectory`, :math:`q_p(\tau)`,
arriving at :math:`T^*`) shows that plan beside the real motion:

- ``/meshcat/planned_path/robot/<geometry>``: a ghost, a semi-transparent copy of the arm's
  visual geometry (the meshes' triangles as loaded, in one flat colour; the stick figure of
  :func:`~rled_control.viz.meshcat.skeleton_model` for an arm without visuals), placed at
  :math:`q_p(\tau)` at every frame: it leads the way, then rests at :math:`q_p(T^*)` (the
  goal configuration) from :math:`T^*` on;
- ``/meshcat/planned_path/tip``: the planned tip path, :math:`h(q_p(\tau))` on the *true*
  kinematics of the arm for τ in [0, T*], a polyline drawn whole from the start (the plan is
  known before the run). Its end is where the planned goal configuration really puts the tip;
  the target marker ``markers/target`` shows :math:`X_d` (the path was planned on the believed
  kinematics, so the two differ by the kinematic error).

The controller's clock τ starts at 0 with the run: the frame at simulated time t shows
:math:`q_p(t - t_0)`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

with warnings.catch_warnings():  # meshcat 0.3.2 imports a pyzmq module deprecated since 17
    warnings.filterwarnings("ignore", "zmq.eventloop.ioloop", DeprecationWarning)
    import meshcat.geometry as mg
    from pinocchio.visualize.meshcat_visualizer import loadPrimitive

from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.controllers.base import Controller
    from rled_control.controllers.parts.reference_path import JointTrajectory
    from rled_control.viz.animation import Playback

Array = NDArray[np.float64]

__all__ = [
    "GHOST_COLOR",
    "GHOST_OPACITY",
    "PLANNED_PATH_NODE",
    "PlannedPathFrames",
    "ghost_geometry",
    "planned_path_frames",
    "planned_path_of",
]

#: Colour of the ghost arm and of the planned tip path (0xRRGGBB), also in the page's legend.
GHOST_COLOR = 0x20A050
#: Opacity of the ghost arm (the real arm stays visible through it).
GHOST_OPACITY = 0.3
#: meshcat path of the planned path's nodes, relative to the visualizer root ``/meshcat``.
PLANNED_PATH_NODE = "planned_path"
#: Samples of q_p over [0, T*] the planned tip path is drawn through (the knots are added).
TIP_PATH_SAMPLES = 200


def planned_path_of(controller: Controller) -> JointTrajectory | None:
    """The planned joint path a controller follows, or ``None`` (no path, or no step 1).

    It is the trajectory of the reference path of the controller's desired-current law
    (``controller.desired_current_law.reference_path.trajectory``).
    """
    law = controller.desired_current_law
    path = None if law is None else law.reference_path
    return None if path is None else path.trajectory


@dataclass(frozen=True)
class PlannedPathFrames:
    """The planned path sampled for a playback.

    Attributes:
        q: q_p at the playback frames (K, n) [rad or m]: the ghost's joints.
        tip_path: h(q_p(τ)) on the true kinematics (S, 3) [m], τ from 0 to T*.
        end_time: T* [s] (controller clock).
    """

    q: Array
    tip_path: Array
    end_time: float


def planned_path_frames(
    trajectory: JointTrajectory, arm: ArmModel, playback: Playback
) -> PlannedPathFrames:
    """Sample ``trajectory`` at the frames of ``playback`` and along [0, T*] for its tip path.

    Raises:
        InvalidParameterError: the trajectory's joints are not the arm's.
    """
    if trajectory.dof != arm.n:
        raise InvalidParameterError(
            "planned_path",
            f"{trajectory.dof} joints",
            f"must have the arm's {arm.n} joints ({', '.join(arm.joint_names)})",
        )
    q, _ = trajectory.evaluate_many(playback.time - playback.time[0])
    samples = np.union1d(np.linspace(0.0, trajectory.end_time, TIP_PATH_SAMPLES), trajectory.times)
    q_samples, _ = trajectory.evaluate_many(samples)
    tip = np.array([arm.full_position(qk) for qk in q_samples])
    return PlannedPathFrames(q=q, tip_path=tip, end_time=trajectory.end_time)


def _triangles(mesh: Any) -> Any:
    """A coal BVH mesh (vertices already scaled) as meshcat triangles, or ``None`` if empty."""
    if mesh.num_tris == 0:
        return None
    triangles = (mesh.tri_indices(k) for k in range(mesh.num_tris))
    faces = np.array([(t[0], t[1], t[2]) for t in triangles], dtype=np.uint32)
    return mg.TriangularMeshGeometry(np.asarray(mesh.vertices(), dtype=np.float32), faces)


def ghost_geometry(geometry_object: Any) -> Any:
    """The meshcat geometry of one visual object for the ghost, or ``None`` if not drawable.

    Primitives as Pinocchio's viewer draws them; a mesh as the triangles Pinocchio loaded
    (scaled by its ``meshScale`` already, so the ghost's transforms carry no scale).
    """
    import coal

    geometry = geometry_object.geometry
    if isinstance(geometry, coal.BVHModelBase):
        return _triangles(geometry)
    if isinstance(geometry, coal.ShapeBase):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # unsupported shapes: None
            return loadPrimitive(geometry_object)
    return None


def ghost_placements(arm: ArmModel, visual_model: Any, q_frames: Array) -> tuple[Array, Array]:
    """World positions (K, G, 3) and quaternions (K, G, 4; x, y, z, w) of the visuals."""
    model = arm.pinocchio_model
    data, visual_data = model.createData(), visual_model.createData()
    n_geoms = len(visual_model.geometryObjects)
    positions = np.empty((len(q_frames), n_geoms, 3))
    quaternions = np.empty((len(q_frames), n_geoms, 4))
    for k, q in enumerate(q_frames):
        pin.forwardKinematics(model, data, arm.to_pinocchio(q))
        pin.updateGeometryPlacements(model, data, visual_model, visual_data)
        for g in range(n_geoms):
            placement = visual_data.oMg[g]
            positions[k, g] = placement.translation
            quaternions[k, g] = pin.Quaternion(placement.rotation).coeffs()
    return positions, quaternions


def _pose_tracks(positions: Array, quaternions: Array, frames: list[float], fps: float) -> Any:
    from meshcat.animation import AnimationClip, AnimationTrack

    tracks = {
        "position": AnimationTrack("position", "vector3", frames=frames, values=positions.tolist()),
        "quaternion": AnimationTrack(
            "quaternion", "quaternion", frames=frames, values=quaternions.tolist()
        ),
    }
    return AnimationClip(tracks=tracks, fps=fps)


def record_planned_path(
    vis: Any, arm: ArmModel, visual_model: Any, planned: PlannedPathFrames, playback: Playback
) -> tuple[dict[Any, Any], Array]:
    """Add the ghost arm and the planned tip path to the visualizer ``vis``.

    Args:
        vis: the meshcat visualizer the scene is recorded with (its root is ``/meshcat``).
        arm: the arm (its model places the visuals).
        visual_model: the visual geometry the real arm is drawn with.
        planned: the planned path at the playback's frames (:func:`planned_path_frames`).
        playback: the playback's frames.

    Returns:
        The ghost's animation clips by node path (empty for a single frame), and the points
        (P, 3) the camera must keep in view [m].
    """
    positions, quaternions = ghost_placements(arm, visual_model, planned.q)
    material = mg.MeshLambertMaterial(
        color=GHOST_COLOR, opacity=GHOST_OPACITY, transparent=True, depthWrite=False
    )
    frames = (playback.frame_time * playback.fps).tolist()
    clips: dict[Any, Any] = {}
    for g, geometry_object in enumerate(visual_model.geometryObjects):
        geometry = ghost_geometry(geometry_object)
        if geometry is None:
            continue
        node = vis[f"{PLANNED_PATH_NODE}/robot/{geometry_object.name}"]
        node.set_object(mg.Mesh(geometry, material))
        start = np.eye(4)
        start[:3, :3] = pin.Quaternion(quaternions[0, g]).toRotationMatrix()
        start[:3, 3] = positions[0, g]
        node.set_transform(start)
        if playback.n_frames >= 2:
            clips[node.path] = _pose_tracks(
                positions[:, g], quaternions[:, g], frames, playback.fps
            )
    line = np.ascontiguousarray(planned.tip_path.T, dtype=np.float32)
    vis[f"{PLANNED_PATH_NODE}/tip"].set_object(
        mg.Line(mg.PointsGeometry(line), mg.LineBasicMaterial(color=GHOST_COLOR, linewidth=2))
    )
    return clips, np.vstack([positions.reshape(-1, 3), planned.tip_path])
