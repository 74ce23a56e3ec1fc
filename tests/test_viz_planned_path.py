"""The planned path in the recorded scene: a ghost arm along q_p(t), its tip path, and no more."""

from __future__ import annotations

import dataclasses
import re
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import umsgpack

from rled_control.controllers.parts.reference_path import JointTrajectory, ReferencePath
from rled_control.errors import InvalidParameterError
from rled_control.results.result import SimulationResult
from rled_control.viz import html, planned_path_of, record
from rled_control.viz.meshcat import SceneRecording
from rled_control.viz.planned_path import GHOST_OPACITY
from tests.arms import load_arm
from tests.browser import synthetic_result

GHOST = "/meshcat/planned_path/robot/"
TIP_PATH = "/meshcat/planned_path/tip"
_UUID = re.compile(rb"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


def elbow_path(q_start: np.ndarray, q_end: np.ndarray, arrival: float) -> JointTrajectory:
    """A path q_start → (a detour) → q_end arriving at ``arrival`` [s]."""
    middle = 0.5 * (q_start + q_end) + np.linspace(0.6, -0.6, q_start.size)
    rate = (q_end - q_start) / arrival
    return JointTrajectory(
        np.array([0.0, 0.5 * arrival, arrival]),
        np.vstack([q_start, middle, q_end]),
        np.vstack([0.0 * q_start, rate, 0.0 * q_end]),
    )


def result_along(path: JointTrajectory, horizon: float, samples: int) -> SimulationResult:
    """The paper arm's synthetic result whose q(t) is the path itself at its samples."""
    arm = load_arm("paper")
    q_start, q_end = path.positions[0], path.positions[-1]
    result = synthetic_result(arm, q_start, q_end, horizon=horizon, samples=samples)
    q, qd = path.evaluate_many(result.t)
    X = np.array([arm.position(qk) for qk in q])
    return dataclasses.replace(result, q=q, qd=qd, X=X, e=X - result.X_d)


PATH = elbow_path(np.array([0.2, 1.4]), np.array([0.9, 0.6]), arrival=2.5)
#: samples 1/30 s apart: at 30 fps and speed 1 the frames are the samples, so the playback's
#: joints are the path's own values (no interpolation between them)
ALONG = result_along(PATH, horizon=4.0, samples=121)


def _decode(recording: SceneRecording) -> list[dict[str, Any]]:
    return [umsgpack.unpackb(command.data) for command in recording.commands]


def _clips(commands: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    return {animation["path"]: animation["clip"] for animation in commands[-1]["animations"]}


def _tracks(clip: dict[str, Any]) -> dict[str, np.ndarray]:
    return {t["name"]: np.array([key["value"] for key in t["keys"]]) for t in clip["tracks"]}


@pytest.fixture(scope="module")
def along() -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The scene of ALONG without and with its own path drawn."""
    return _decode(record(ALONG)), _decode(record(ALONG, planned_path=PATH))


def test_the_ghost_moves_as_the_robot_when_the_run_follows_the_path(
    along: tuple[list[dict[str, Any]], list[dict[str, Any]]],
) -> None:
    """Each visual has a ghost whose keyed poses equal the robot's where q(t) = q_p(t).

    The ghost's meshes are transparent (the robot shows through).
    """
    _, commands = along
    clips = _clips(commands)
    arm = load_arm("paper")
    names = [geometry.name for geometry in arm.visual_model().geometryObjects]
    assert names
    for name in names:
        robot = _tracks(clips[f"/meshcat/robot/visuals/{name}"])
        ghost = _tracks(clips[GHOST + name])
        for track in (".position", ".quaternion"):
            np.testing.assert_allclose(ghost[track], robot[track], atol=1e-9)
    ghosts = [c for c in commands if c["type"] == "set_object" and c["path"].startswith(GHOST)]
    assert sorted(c["path"] for c in ghosts) == sorted(GHOST + name for name in names)
    for command in ghosts:
        (material,) = command["object"]["materials"]
        assert material["transparent"] is True and material["opacity"] == GHOST_OPACITY < 1.0


def test_the_path_adds_its_own_nodes_and_nothing_else(
    along: tuple[list[dict[str, Any]], list[dict[str, Any]]],
) -> None:
    """With the path removed again, the scene is the one recorded without it.

    The path is the motion itself here, so the camera's view is the same; every command not
    under ``planned_path`` (uuids aside) and every other animation clip are unchanged.
    """
    without, with_path = along
    assert not any("planned_path" in c["path"] for c in without)

    def normalized(commands: list[dict[str, Any]]) -> list[bytes]:
        seen: dict[bytes, bytes] = {}
        kept = []
        for command in commands:
            if command["path"].startswith("/meshcat/planned_path"):
                continue
            if command["type"] == "set_animation":
                command = dict(command)
                command["animations"] = [
                    a for a in command["animations"] if "planned_path" not in a["path"]
                ]
            data = umsgpack.packb(command)
            kept.append(
                _UUID.sub(lambda m: seen.setdefault(m.group(0), b"%036d" % len(seen)), data)
            )
        return kept

    assert normalized(with_path) == normalized(without)
    assert len(with_path) > len(without)


def test_the_ghost_rests_at_the_goal_after_arrival() -> None:
    """Frames at or after T* show the ghost at q_p(T*); before, it moves."""
    arm = load_arm("paper")
    result = synthetic_result(arm, np.array([0.2, 1.4]), np.array([0.9, 0.6]), horizon=4.0)
    path = elbow_path(np.array([0.2, 1.4]), np.array([-0.4, 1.9]), arrival=1.5)
    commands = _decode(record(result, fps=20.0, speed=1.0, planned_path=path))
    clip = next(c for p, c in _clips(commands).items() if p.startswith(GHOST + "link2"))
    times = np.array([key["time"] for key in clip["tracks"][0]["keys"]]) / clip["fps"]
    positions = _tracks(clip)[".position"]
    after = times >= path.end_time
    assert after.sum() >= 2 and (~after).sum() >= 2
    np.testing.assert_array_equal(positions[after], np.repeat(positions[-1:], after.sum(), 0))
    assert np.ptp(positions[~after], axis=0).max() > 0.05  # [m]


def test_the_planned_tip_path_runs_from_start_to_goal_through_the_knots(
    along: tuple[list[dict[str, Any]], list[dict[str, Any]]],
) -> None:
    """The polyline's points are h(q_p(τ)) on the true arm, from τ = 0 to T*.

    Every knot's tip is among them; the line is not animated (the plan is drawn whole from
    the start).
    """
    _, commands = along
    arm = load_arm("paper")
    (line,) = [c for c in commands if c["type"] == "set_object" and c["path"] == TIP_PATH]
    (geometry,) = line["object"]["geometries"]
    attribute = geometry["data"]["attributes"]["position"]
    points = np.frombuffer(attribute["array"].data, dtype=np.float32).reshape(-1, 3)
    knots = np.array([arm.full_position(q) for q in PATH.positions])
    np.testing.assert_allclose(points[0], knots[0], atol=1e-6)
    np.testing.assert_allclose(points[-1], knots[-1], atol=1e-6)
    assert np.linalg.norm(knots[:, None] - points[None], axis=2).min(axis=1).max() < 1e-6
    assert len(points) > 100
    assert TIP_PATH not in _clips(commands)


def test_the_legend_names_the_planned_path_only_when_drawn() -> None:
    """The page's legend has the planned-path entry with a path and not without."""
    assert "planned path" in html(ALONG, planned_path=PATH)
    assert "planned path" not in html(ALONG)


def test_a_path_for_another_arm_is_refused() -> None:
    """A trajectory with a different number of joints: InvalidParameterError naming both."""
    three = elbow_path(np.zeros(3), np.ones(3), arrival=1.0)
    with pytest.raises(InvalidParameterError, match="3 joints.*2 joints"):
        record(ALONG, planned_path=three)


def test_planned_path_of_reads_the_reference_path_of_step_1() -> None:
    """The trajectory of desired_current_law.reference_path; None without a law or a path.

    The paper's controller (a real one, from its config) has no path.
    """
    from rled_control.scenario import load_scenario
    from tests.test_viz_browser import CASE1

    assert planned_path_of(load_scenario(CASE1).resolve().controller()) is None
    reference = ReferencePath(PATH, np.ones(2))
    with_path = SimpleNamespace(desired_current_law=SimpleNamespace(reference_path=reference))
    assert planned_path_of(with_path) is PATH  # type: ignore[arg-type]
    assert planned_path_of(SimpleNamespace(desired_current_law=None)) is None  # type: ignore[arg-type]
