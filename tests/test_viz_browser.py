"""The exported HTML in a real browser (headless Chromium): offline, timed, complete.

Pages are the files :func:`rled_control.viz.to_html` writes, opened from disk. The paper's
robot plays its real case-1 simulation; the UR5 plays a synthetic move (the viewer does not
care where q(t) came from) with its DAE meshes, whose joint housings carry several materials;
the paper's arm stripped of every ``<visual>`` plays as a stick figure.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.results.result import SimulationResult
from rled_control.viz import to_html
from rled_control.viz.viewer_patch import bundled_viewer_js, patched_viewer_js
from tests.arms import PAPER_URDF, load_arm
from tests.browser import (
    ViewerPage,
    arm_without_visuals,
    browser,  # noqa: F401 (fixture)
    differing_pixels,
    keep_screenshot,
    open_viewer,
    synthetic_result,
)

pytestmark = pytest.mark.browser

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
CASE1_COMPOSITE = REPO / "configs" / "paper_case1_composite.yaml"
SPEED = {"paper": 2.0, "ur5": 1.0, "no_visuals": 1.0}
#: UR5 poses with the shoulder, elbow and wrist housings in view.
UR5_START = np.array([0.3, -1.2, 1.4, -1.8, -1.57, 0.0])
UR5_END = np.array([1.1, -0.9, 1.1, -1.6, -1.3, 0.6])


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], SimulationResult]:
    """The result played for each page name, computed when first asked for."""

    @functools.cache
    def result(name: str) -> SimulationResult:
        if name == "paper":
            from rled_control.scenario import load_scenario, simulate

            return simulate(load_scenario(CASE1), progress=False)
        if name == "ur5":
            return synthetic_result(load_arm("ur5"), UR5_START, UR5_END, horizon=3.0)
        bare = arm_without_visuals(PAPER_URDF, tmp_path_factory.mktemp("urdf"))
        return synthetic_result(bare, np.array([0.2, 1.4]), np.array([0.9, 0.6]))

    return result


@pytest.fixture(scope="module")
def pages(
    results: Callable[[str], SimulationResult], tmp_path_factory: pytest.TempPathFactory
) -> Callable[[str], Path]:
    """The exported HTML file of each page name, written when first asked for."""
    folder = tmp_path_factory.mktemp("html")

    @functools.cache
    def page(name: str) -> Path:
        return to_html(results(name), folder / f"{name}.html", fps=30.0, speed=SPEED[name])

    return page


@pytest.fixture(scope="module", params=["paper", "ur5", "no_visuals"])
def loaded(
    request: pytest.FixtureRequest,
    browser: Any,  # noqa: F811 (the fixture)
    pages: Callable[[str], Path],
) -> tuple[str, ViewerPage]:
    name = request.param
    return name, open_viewer(browser, pages(name).resolve().as_uri())


def test_page_loads_offline_without_errors(loaded: tuple[str, ViewerPage]) -> None:
    """No page or console error; every request was the file itself (or inline data)."""
    _, viewer = loaded
    assert viewer.errors == []
    assert viewer.outside() == []
    assert viewer.requests[0] == viewer.url


def test_duration_is_horizon_over_speed(
    loaded: tuple[str, ViewerPage], results: Callable[[str], SimulationResult]
) -> None:
    """The viewer's animation lasts (t_N - t_0) / speed, to float precision."""
    name, viewer = loaded
    horizon = float(results(name).t[-1] - results(name).t[0])
    duration = viewer.page.evaluate("viewer.animator.duration")
    assert duration == pytest.approx(horizon / SPEED[name], rel=1e-6)


def _halfway(result: SimulationResult) -> float:
    """The first time [s] the tip is at half its initial distance from the target."""
    distance = np.linalg.norm(result.e, axis=1)
    return float(result.t[np.argmax(distance <= 0.5 * distance[0])] - result.t[0])


def test_seeking_to_three_times_gives_three_different_views(
    loaded: tuple[str, ViewerPage], results: Callable[[str], SimulationResult]
) -> None:
    """Frames at the start, halfway to the target and at the end differ pairwise."""
    name, viewer = loaded
    duration = viewer.page.evaluate("viewer.animator.duration")
    images = []
    for time in (0.0, _halfway(results(name)) / SPEED[name], duration):
        viewer.seek(time)
        images.append(viewer.canvas())
        keep_screenshot(images[-1], f"{name}_at_{time:.2f}s")
    for i, j in ((0, 1), (1, 2), (0, 2)):
        assert differing_pixels(images[i], images[j]) > 500, (i, j)


def test_robot_and_markers_are_drawn(loaded: tuple[str, ViewerPage]) -> None:
    """The robot, the target and the believed-tip marker are on screen.

    Hiding the robot changes over 1 % of the view, hiding either marker changes some pixels
    too; the canvas is not one flat colour.
    """
    _, viewer = loaded
    viewer.seek(0.0)
    image = viewer.canvas()
    area = image.shape[0] * image.shape[1]
    assert viewer.node_pixels(["meshcat", "robot"]) > 0.01 * area
    for marker in ("target", "believed_tip"):
        assert viewer.node_pixels(["meshcat", "markers", marker]) > 30, marker
    assert image.reshape(-1, 3).std(axis=0).max() > 10.0


def _broken_material_groups(viewer: ViewerPage) -> dict[str, int]:
    """Draw groups of robot meshes whose material slot is not a material (three.js skips)."""
    return dict(
        viewer.page.evaluate(
            """() => {
            let groups = 0, broken = 0;
            viewer.scene_tree.find(["meshcat", "robot"]).object.traverse(o => {
                if (o.isMesh && Array.isArray(o.material)) {
                    for (const g of o.geometry.groups) {
                        groups++;
                        const m = o.material[g.materialIndex];
                        if (!(m && m.isMaterial)) broken++;
                    }
                }
            });
            return {groups, broken};
        }"""
        )
    )


def test_ur5_housings_are_drawn_only_with_the_patch(
    browser: Any,  # noqa: F811
    pages: Callable[[str], Path],
    tmp_path: Path,
) -> None:
    """The UR5's multi-material housings need the patch to be drawn.

    With the bundled viewer some UR5 draw groups have no material and the robot covers fewer
    pixels; with the patched one no group is broken and the robot covers strictly more.
    """
    page = pages("ur5").read_text()
    assert page.count(patched_viewer_js()) == 1
    unpatched = tmp_path / "ur5_unpatched.html"
    unpatched.write_text(page.replace(patched_viewer_js(), bundled_viewer_js()))

    counts = {}
    for label, path in (("patched", pages("ur5")), ("unpatched", unpatched)):
        viewer = open_viewer(browser, path.resolve().as_uri())
        viewer.seek(0.0)
        keep_screenshot(viewer.canvas(), f"ur5_{label}")
        counts[label] = (viewer.node_pixels(["meshcat", "robot"]), _broken_material_groups(viewer))
        viewer.page.context.close()
    (patched_pixels, patched_groups), (unpatched_pixels, unpatched_groups) = (
        counts["patched"],
        counts["unpatched"],
    )
    assert unpatched_groups["broken"] > 0
    assert patched_groups["broken"] == 0 and patched_groups["groups"] > 0
    print(f"UR5 robot pixels and draw groups: {counts}")
    assert patched_pixels > 1.05 * unpatched_pixels, counts


def test_the_believed_tip_marker_lands_on_the_true_tip_with_the_composite_term(
    browser: Any,  # noqa: F811
    results: Callable[[str], SimulationResult],
    pages: Callable[[str], Path],
    tmp_path: Path,
) -> None:
    """At the end of the playback the magenta marker is where h(q, θ̂_J) is: on the tip.

    Paper case 1 with the composite term (configs/paper_case1_composite.yaml): the drawn
    believed-tip and tip markers are within 0.1 mm of each other at the last frame, while
    for the paper's law (configs/paper_case1.yaml) they are as far apart as the result's
    final ‖h(q, θ̂_J) − X‖ says (29 mm), to 0.1 mm (the viewer's float32 tracks).
    """
    from rled_control.results.believed import believed_tip_error
    from rled_control.scenario import load_scenario, simulate

    composite = simulate(load_scenario(CASE1_COMPOSITE), progress=False)
    composite_page = to_html(composite, tmp_path / "composite.html", fps=30.0, speed=2.0)
    gaps = {}
    for label, result, page in (
        ("paper_law", results("paper"), pages("paper")),
        ("composite", composite, composite_page),
    ):
        viewer = open_viewer(browser, page.resolve().as_uri())
        viewer.seek(viewer.page.evaluate("viewer.animator.duration"))
        keep_screenshot(viewer.canvas(), f"believed_tip_{label}_at_end")
        tip = viewer.node_position(["meshcat", "markers", "tip"])
        believed = viewer.node_position(["meshcat", "markers", "believed_tip"])
        viewer.page.context.close()
        epsilon = believed_tip_error(result)
        assert epsilon is not None
        gaps[label] = (float(np.linalg.norm(believed - tip)), float(np.linalg.norm(epsilon[-1])))
    drawn, computed = gaps["paper_law"]
    assert computed > 0.02 and drawn == pytest.approx(computed, abs=1e-4)
    drawn, computed = gaps["composite"]
    assert computed < 1e-6 and drawn < 1e-4, gaps
