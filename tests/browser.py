"""Helpers of the viz tests: headless Chromium through Playwright, and results to play.

Chromium is Debian's (``/usr/bin/chromium``, or ``$RLED_CHROMIUM``), driven by the Playwright
Python package; no browser is ever downloaded. Where either is missing the browser tests skip
with the reason, except under CI (``$CI`` set and not ``0``/``false``), where that is a failure.

Set ``RLED_VIZ_SCREENSHOTS=DIR`` to keep the screenshots the tests take (to look at them).
Pixel measures compare two renders of the same page state: the robot's pixels are those that
change when the robot's scene node is hidden, so they do not depend on colours or lighting.
"""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import pytest

from rled_control.arm.model import ArmModel
from rled_control.results.result import SimulationResult

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 800, "height": 600}
#: A pixel differs between two renders when one of its channels moves by more than this.
PIXEL_THRESHOLD = 40


def in_ci() -> bool:
    """Whether the tests run under CI, where a browser test may not skip."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def chromium_executable() -> str:
    """The Chromium to drive; skips (fails under CI) when it or Playwright is missing."""
    path = os.environ.get("RLED_CHROMIUM", "/usr/bin/chromium")
    reason = None
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError as error:
        reason = f"the playwright Python package is not installed ({error})"
    if reason is None and not (os.path.isfile(path) and os.access(path, os.X_OK)):
        found = shutil.which("chromium")
        reason = (
            f"no Chromium at {path} (install Debian's `chromium` package"
            + (f"; or set RLED_CHROMIUM={found}" if found else "")
            + ")"
        )
    if reason is not None:
        if in_ci():
            pytest.fail(f"browser tests must run under CI: {reason}")
        pytest.skip(reason)
    return path


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """One headless Chromium per test module (each test opens its own context).

    Module scope, not session: each module imports this fixture, which makes it a fixture of
    its own there, and Playwright's sync API allows one running instance at a time.
    """
    executable = chromium_executable()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        instance = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        try:
            yield instance
        finally:
            instance.close()


def _same_document(url: str, page_url: str) -> bool:
    """Whether ``url`` is the page itself (a file) or on its server, or inline data."""
    if url.startswith(("data:", "blob:")):
        return True
    here, there = urlsplit(page_url), urlsplit(url)
    if here.scheme == "file":
        return url == page_url
    return (there.scheme, there.netloc) == (here.scheme, here.netloc)


@dataclass
class ViewerPage:
    """A page showing a meshcat viewer, with what it reported.

    Attributes:
        page: the Playwright page.
        url: the page's address.
        errors: uncaught page errors and console errors.
        requests: every URL the page requested.
    """

    page: Any
    url: str
    errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)

    def outside(self) -> list[str]:
        """Requests to anything but the page (a file) or its server, and inline data."""
        return [url for url in self.requests if not _same_document(url, self.url)]

    def settle(self) -> None:
        """Let the viewer render the current state (two animation frames)."""
        self.page.evaluate(
            "new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
        )

    def seek(self, time: float) -> None:
        """Pause the animation and show it at ``time`` [s] of playback."""
        self.page.evaluate(
            "t => { viewer.animator.pause(); viewer.animator.seek(t);"
            " viewer.animator.display_progress(t); }",
            time,
        )
        self.settle()

    def canvas(self) -> np.ndarray:
        """The 3-D view as an (H, W, 3) uint8 array, without controls or legend."""
        from PIL import Image

        self.page.evaluate(
            "() => { viewer.gui.close();"
            " const legend = document.getElementById('rled-legend');"
            " if (legend) legend.style.display = 'none'; }"
        )
        self.settle()
        png = self.page.locator("#meshcat-pane canvas").screenshot()
        return np.asarray(Image.open(BytesIO(png)).convert("RGB"))

    def set_visible(self, path: list[str], visible: bool) -> None:
        """Show or hide a scene node (e.g. ``["meshcat", "robot"]``)."""
        self.page.evaluate(
            "([path, visible]) => { viewer.set_property(path, 'visible', visible);"
            " viewer.set_dirty(); }",
            [path, visible],
        )
        self.settle()

    def node_position(self, path: list[str]) -> np.ndarray:
        """Where the node at ``path`` is drawn now: its world position in the scene (3,)."""
        position = self.page.evaluate(
            "path => { const o = viewer.scene_tree.find(path).object;"
            " o.updateMatrixWorld(true); const m = o.matrixWorld.elements;"
            " return [m[12], m[13], m[14]]; }",
            path,
        )
        return np.asarray(position, dtype=float)

    def node_pixels(self, path: list[str]) -> int:
        """How many pixels the node at ``path`` covers (changed when it is hidden)."""
        shown = self.canvas()
        self.set_visible(path, False)
        hidden = self.canvas()
        self.set_visible(path, True)
        return differing_pixels(shown, hidden)


def open_viewer(browser: Any, url: str, timeout_ms: float = 60_000) -> ViewerPage:
    """Open ``url`` in a fresh context; wait until the viewer and its animation are loaded.

    Every request is recorded; one that leaves the page (see :meth:`ViewerPage.outside`) is
    aborted, so the tests never reach the network.
    """
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    viewer = ViewerPage(page, url)
    page.on("pageerror", lambda error: viewer.errors.append(f"pageerror: {error}"))
    page.on(
        "console",
        lambda message: (
            viewer.errors.append(f"console.error: {message.text}")
            if message.type == "error"
            else None
        ),
    )
    page.on("request", lambda request: viewer.requests.append(request.url))

    def route(route: Any) -> None:
        if _same_document(route.request.url, url):
            route.continue_()
        else:
            route.abort()

    context.route("**/*", route)
    page.goto(url)
    page.wait_for_function(
        "() => window.viewer && viewer.animator && viewer.animator.duration > 0",
        timeout=timeout_ms,
    )
    viewer.settle()
    return viewer


def keep_screenshot(image: np.ndarray, name: str) -> None:
    """Save ``image`` as ``$RLED_VIZ_SCREENSHOTS/name.png`` when that folder is set."""
    folder = os.environ.get("RLED_VIZ_SCREENSHOTS")
    if folder:
        from PIL import Image

        os.makedirs(folder, exist_ok=True)
        Image.fromarray(image).save(os.path.join(folder, f"{name}.png"))


def differing_pixels(a: np.ndarray, b: np.ndarray) -> int:
    """Pixels where some channel of ``a`` and ``b`` differs by more than the threshold."""
    delta = np.abs(a.astype(int) - b.astype(int)).max(axis=2)
    return int(np.count_nonzero(delta > PIXEL_THRESHOLD))


def color_pixels(image: np.ndarray, rgb: int, tolerance: int = 40) -> int:
    """Pixels within ``tolerance`` (per channel) of the colour ``0xRRGGBB``."""
    target = np.array([(rgb >> 16) & 0xFF, (rgb >> 8) & 0xFF, rgb & 0xFF])
    return int(np.count_nonzero(np.abs(image.astype(int) - target).max(axis=2) <= tolerance))


# ---------------------------------------------------------------------------- results
def arm_without_visuals(urdf: Path, folder: Path) -> ArmModel:
    """The paper's arm from a copy of ``urdf`` with every ``<visual>`` removed."""
    bare = folder / "no_visuals.urdf"
    bare.write_text(re.sub(r"<visual>.*?</visual>", "", urdf.read_text(), flags=re.S))
    return ArmModel.from_urdf(bare, tip="tip", task_axes="xy", gravity=(0.0, -9.81, 0.0))


def synthetic_result(
    arm: ArmModel,
    q_start: np.ndarray,
    q_end: np.ndarray,
    *,
    horizon: float = 4.0,
    samples: int = 201,
) -> SimulationResult:
    """A smooth move q_start → q_end with a kinematic estimate converging to nominal.

    θ̂_J(t) = θ_nominal (1 + 0.3 e^{-t}) (the regressor's parameters), X_d = h(q_end); the
    other series are zeros. The record describes the arm as ``run_closed_loop`` does, so the
    viewer rebuilds the arm from it.
    """
    from rled_control.controllers.spid.law import SPIDBounds, spid_estimate_info
    from rled_control.kinematics import KinematicRegressor
    from tests.records import run_record

    regressor = KinematicRegressor(arm)
    t = np.linspace(0.0, horizon, samples)
    blend = 0.5 - 0.5 * np.cos(np.pi * t / horizon)  # 0 → 1, at rest at both ends
    q = q_start + blend[:, None] * (q_end - q_start)
    theta = regressor.theta_nominal * (1.0 + 0.3 * np.exp(-t))[:, None]
    zeros_n = np.zeros((samples, arm.n))
    X = np.array([arm.position(qk) for qk in q])
    X_d = arm.position(q_end)
    spread = np.abs(regressor.theta_nominal) + 1.0
    bounds = SPIDBounds(regressor.theta_nominal - spread, regressor.theta_nominal + spread)
    infos = spid_estimate_info(arm.n, regressor.l, bounds)
    series = {info.name: zeros_n + 1.0 for info in infos}
    series["theta_J"] = theta
    return SimulationResult(
        t=t,
        q=q,
        qd=np.gradient(q, t, axis=0),
        I=zeros_n,
        I_d=zeros_n,
        u=zeros_n,
        X=X,
        e=X - X_d,
        estimates=series,
        record=run_record(
            arm,
            target=X_d,
            horizon=horizon,
            estimates=infos,
            parameter_names=regressor.names,
        ),
    )
