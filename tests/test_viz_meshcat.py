"""The recorded meshcat scene: the animation matches the model, frame by frame."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from rled_control.kinematics import KinematicRegressor
from rled_control.viz import html, notebook, record, to_html
from rled_control.viz.animation import Playback, sample_playback
from rled_control.viz.meshcat import (
    MAX_TRAIL_PIECES,
    SceneRecording,
    html_document,
    record_scene,
    skeleton_model,
)
from tests.arms import PAPER_URDF, load_arm
from tests.browser import arm_without_visuals, synthetic_result


def _decode(recording: SceneRecording) -> list[dict[str, Any]]:
    return [umsgpack.unpackb(command.data) for command in recording.commands]


@pytest.fixture(scope="module", params=["paper", "ur5", "panda"])
def recorded(request: pytest.FixtureRequest) -> tuple[str, Playback, list[dict[str, Any]]]:
    arm = load_arm(request.param)
    rng = np.random.default_rng(7)
    q_start, q_end = rng.uniform(-1.5, 1.5, (2, arm.n))
    result = synthetic_result(arm, q_start, q_end, horizon=2.0, samples=81)
    playback = sample_playback(result, arm, KinematicRegressor(arm), fps=20.0, speed=0.5)
    return request.param, playback, _decode(record_scene(arm, playback))


def _clips(commands: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    return {animation["path"]: animation["clip"] for animation in commands[-1]["animations"]}


def test_animation_comes_last_and_every_clip_spans_the_playback(
    recorded: tuple[str, Playback, list[dict[str, Any]]],
) -> None:
    """set_animation is the last command; each track runs from 0 to horizon/speed exactly."""
    _, playback, commands = recorded
    assert commands[-1]["type"] == "set_animation"
    assert all(command["type"] != "set_animation" for command in commands[:-1])
    for clip in _clips(commands).values():
        for track in clip["tracks"]:
            times = [key["time"] / clip["fps"] for key in track["keys"]]
            assert times[0] == 0.0
            assert times[-1] == pytest.approx(playback.duration, rel=1e-12)
            assert all(b > a for a, b in zip(times, times[1:], strict=False))


def test_robot_clips_follow_pinocchio_placements(
    recorded: tuple[str, Playback, list[dict[str, Any]]],
) -> None:
    """Every visual's keyed position/quaternion equals Pinocchio's oMg at that frame's q."""
    name, playback, commands = recorded
    arm = load_arm(name)
    visual_model = arm.visual_model()
    data, visual_data = arm.pinocchio_model.createData(), pin.GeometryData(visual_model)
    clips = _clips(commands)
    for g, geometry in enumerate(visual_model.geometryObjects):
        clip = clips[f"/meshcat/robot/visuals/{geometry.name}"]
        tracks = {track["name"]: track["keys"] for track in clip["tracks"]}
        assert len(tracks[".position"]) == playback.n_frames
        for k in range(0, playback.n_frames, 7):
            pin.forwardKinematics(arm.pinocchio_model, data, arm.to_pinocchio(playback.q[k]))
            pin.updateGeometryPlacements(arm.pinocchio_model, data, visual_model, visual_data)
            placement = visual_data.oMg[g]
            np.testing.assert_allclose(
                tracks[".position"][k]["value"], placement.translation, atol=1e-9
            )
            x, y, z, w = tracks[".quaternion"][k]["value"]
            rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
            np.testing.assert_allclose(rotation, placement.rotation, atol=1e-9)


def test_paths_are_drawn_as_the_tip_goes(
    recorded: tuple[str, Playback, list[dict[str, Any]]],
) -> None:
    """The paths are drawn as the tip goes.

    Each path piece holds consecutive tip positions and appears when the tip reaches its end;
    together the pieces hold the whole path, and all show at the last frame.
    """
    _, playback, commands = recorded
    clips = _clips(commands)
    pieces = {
        command["path"]: command["object"]
        for command in commands
        if command["type"] == "set_object" and "/trails/tip/" in command["path"]
    }
    assert 1 <= len(pieces) <= MAX_TRAIL_PIECES
    covered = []
    for path, obj in sorted(pieces.items()):
        (geometry,) = obj["geometries"]
        attribute = geometry["data"]["attributes"]["position"]
        points = np.frombuffer(attribute["array"].data, dtype=np.float32).reshape(-1, 3)
        # the piece's points are frames i0..i1 of the tip path
        distances = np.linalg.norm(playback.tip[:, None, :] - points[None], axis=2)
        indices = distances.argmin(axis=0)
        assert distances.min(axis=0).max() < 1e-6
        np.testing.assert_array_equal(np.diff(indices), 1)
        covered.extend(indices.tolist())
        keys = clips[path]["tracks"][0]["keys"]
        fps = clips[path]["fps"]
        shown = [key["time"] / fps for key in keys if key["value"]]
        assert shown[0] == pytest.approx(playback.frame_time[indices[-1]], rel=1e-12)
        assert keys[-1]["value"] is True
    assert sorted(set(covered)) == list(range(playback.n_frames))


def test_markers_start_at_the_first_frame(
    recorded: tuple[str, Playback, list[dict[str, Any]]],
) -> None:
    """The target sits at X_d; the tip markers' first transforms are the first frame's."""
    _, playback, commands = recorded
    transforms = {
        command["path"]: np.array(command["matrix"]).reshape(4, 4).T
        for command in commands
        if command["type"] == "set_transform"
    }
    for name, expected in (
        ("target", playback.target),
        ("tip", playback.tip[0]),
        ("believed_tip", playback.believed_tip[0]),
    ):
        np.testing.assert_allclose(transforms[f"/meshcat/markers/{name}"][:3, 3], expected)


def test_html_is_self_contained(tmp_path: Path) -> None:
    """The page inlines every script and links nothing: no src=, href= or @import."""
    arm = load_arm("paper")
    result = synthetic_result(arm, np.zeros(2), np.array([0.5, 0.5]), horizon=1.0, samples=11)
    path = to_html(result, tmp_path / "sub" / "paper.html", fps=10)
    page = path.read_text()
    assert page.startswith("<!DOCTYPE html>") and len(page) == len(html(result, fps=10))
    markup = page.replace(html_document(None).split("<script>")[1].split("</script>")[0], "")
    assert not re.search(r"<(script|img|link|iframe)[^>]*\b(src|href)\s*=", markup)
    assert "@import" not in markup


def test_export_of_a_primitives_only_robot(tmp_path: Path) -> None:
    """A result of a robot without meshes (the paper's: boxes, cylinders, a sphere) exports.

    Every ``<visual>`` of the URDF becomes one animated robot node.
    """
    arm = load_arm("paper")
    assert arm.urdf.mesh_uris == ()
    result = synthetic_result(arm, np.zeros(2), np.array([0.5, 0.5]), horizon=1.0, samples=11)
    recording = record(result, fps=10)
    robot_clips = [path for path in _clips(_decode(recording)) if "/robot/visuals/" in path]
    assert len(robot_clips) == arm.urdf_text.count("<visual>") > 0
    path = to_html(result, tmp_path / "paper.html", fps=10)
    assert path.read_text().count("<title>") == 1


def test_robot_without_visuals_is_drawn_as_a_stick_figure(tmp_path: Path) -> None:
    """A URDF without any ``<visual>`` is drawn as a stick figure.

    One cylinder per joint-to-joint (and joint-to-tip) offset, one sphere per joint, animated
    like meshes.
    """
    arm = arm_without_visuals(PAPER_URDF, tmp_path)
    assert len(arm.visual_model().geometryObjects) == 0
    skeleton = skeleton_model(arm)
    links = [g for g in skeleton.geometryObjects if g.name.startswith("skeleton_link")]
    joints = [g for g in skeleton.geometryObjects if g.name.startswith("skeleton_joint")]
    assert len(joints) == arm.n
    assert len(links) == arm.n  # joint1 sits at the base origin: joint2 and the tip remain
    result = synthetic_result(arm, np.zeros(2), np.array([0.5, 0.5]), horizon=1.0, samples=11)
    robot_clips = [path for path in _clips(_decode(record(result, fps=10))) if "/robot/" in path]
    assert len(robot_clips) == len(skeleton.geometryObjects)


def test_notebook_embeds_the_same_page() -> None:
    """``notebook()`` puts the exported page, escaped, in an iframe's srcdoc."""
    import html as html_escapes

    arm = load_arm("paper")
    result = synthetic_result(arm, np.zeros(2), np.array([0.5, 0.5]), horizon=1.0, samples=11)
    cell = notebook(result, height=300, fps=10)._repr_html_()
    match = re.search(r'srcdoc="([^"]*)"', cell)
    assert match and "height: 300px" in cell
    page = html_escapes.unescape(match[1])
    assert page.startswith("<!DOCTYPE html>") and len(page) == len(html(result, fps=10))
