"""The planned path in a real browser (headless Chromium): the ghost is drawn, where the plan is.

The page is the paper arm's synthetic move with a planned path that detours from it (so the
ghost and the robot part ways), exported by :func:`rled_control.viz.to_html` and opened from
disk; the page without the path is the control.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from rled_control.viz import to_html
from tests.arms import load_arm
from tests.browser import (
    ViewerPage,
    browser,  # noqa: F401 (fixture)
    keep_screenshot,
    open_viewer,
    synthetic_result,
)
from tests.test_viz_planned_path import elbow_path

pytestmark = pytest.mark.browser

Q_START, Q_END = np.array([0.2, 1.4]), np.array([0.9, 0.6])
PATH = elbow_path(Q_START, np.array([-0.4, 1.9]), arrival=1.5)
GHOST = ["meshcat", "planned_path", "robot"]


@pytest.fixture(scope="module")
def pages(browser: Any, tmp_path_factory: pytest.TempPathFactory) -> dict[str, ViewerPage]:  # noqa: F811
    """The page with the planned path and the one without, loaded."""
    arm = load_arm("paper")
    result = synthetic_result(arm, Q_START, Q_END, horizon=3.0)
    folder = tmp_path_factory.mktemp("planned")
    loaded = {}
    for name, path in (("with", PATH), ("without", None)):
        page = to_html(result, folder / f"{name}.html", planned_path=path)
        loaded[name] = open_viewer(browser, page.resolve().as_uri())
    return loaded


def _has_ghost(viewer: ViewerPage) -> bool:
    return bool(
        viewer.page.evaluate("() => 'planned_path' in viewer.scene_tree.find(['meshcat']).children")
    )


def test_the_page_without_a_path_has_no_ghost(pages: dict[str, ViewerPage]) -> None:
    """No planned_path node in the scene tree without a path; one with it; no page error."""
    assert not _has_ghost(pages["without"])
    assert _has_ghost(pages["with"])
    assert pages["with"].errors == [] and pages["with"].outside() == []


def test_the_ghost_and_its_tip_path_cover_pixels(pages: dict[str, ViewerPage]) -> None:
    """Hiding the ghost, or the planned tip path, changes pixels of the view."""
    viewer = pages["with"]
    viewer.seek(0.75)  # halfway along the plan: the ghost is off the robot
    keep_screenshot(viewer.canvas(), "planned_path_at_0.75s")
    area = 800 * 600
    ghost = viewer.node_pixels(GHOST)
    tip_path = viewer.node_pixels(["meshcat", "planned_path", "tip"])
    print(f"ghost pixels {ghost}, planned tip path pixels {tip_path}")
    assert ghost > 0.005 * area
    assert tip_path > 50


def _in_base_frame(viewer: ViewerPage, path: list[str]) -> np.ndarray:
    """Where the node at ``path`` is drawn now, in the frame of the ``/meshcat`` node (3,)."""
    position = viewer.page.evaluate(
        """path => { const root = viewer.scene_tree.find(['meshcat']).object;
        const o = viewer.scene_tree.find(path).object; root.updateMatrixWorld(true);
        const p = o.getWorldPosition(o.position.clone()); root.worldToLocal(p);
        return [p.x, p.y, p.z]; }""",
        path,
    )
    return np.asarray(position, dtype=float)


@pytest.mark.parametrize("time", [0.0, 0.7, 1.5, 2.5])  # on the 30 fps frame grid
def test_the_ghost_is_drawn_at_the_planned_configuration(
    pages: dict[str, ViewerPage], time: float
) -> None:
    """Each ghost node's world pose in the page is the visual's placement at q_p(t).

    (In the frame of the ``/meshcat`` node, the arm's base frame.) At 2.5 s, after T* = 1.5 s,
    that is the goal configuration.
    """
    viewer = pages["with"]
    viewer.seek(time)
    arm = load_arm("paper")
    model, visual_model = arm.pinocchio_model, arm.visual_model()
    data, visual_data = model.createData(), visual_model.createData()
    q, _ = PATH.evaluate(time)
    pin.forwardKinematics(model, data, arm.to_pinocchio(q))
    pin.updateGeometryPlacements(model, data, visual_model, visual_data)
    for g, geometry in enumerate(visual_model.geometryObjects):
        drawn = _in_base_frame(viewer, [*GHOST, geometry.name])
        np.testing.assert_allclose(
            drawn, visual_data.oMg[g].translation, atol=1e-5, err_msg=geometry.name
        )
