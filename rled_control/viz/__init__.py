"""Browser playback of a simulation: live meshcat viewer, self-contained HTML, notebooks.

Visualisation stays out of the model, plant and controller: everything here reads a finished
:class:`~rled_control.results.result.SimulationResult` (and rebuilds the arm and its believed
kinematics from the result's record unless they are given).

- :func:`to_html` (alias :func:`export_html`) writes one HTML file that plays the animation
  offline, with meshcat's play/pause/time controls, requesting nothing from the network;
- :func:`play` serves the animation from a meshcat server it starts and stops;
- :func:`notebook` embeds the same page inline in a Jupyter notebook;
- :func:`record` gives the meshcat commands themselves.

The animation shows the robot's visual geometry moving, the target X_d, the true tip and its
path drawn as it goes, and the tip the controller believes in, h(q, θ̂_J(t)), with its path.
Given a ``planned_path`` (the joint path q_p(τ) a controller follows, see
:func:`planned_path_of`), it also shows a ghost arm moving along it and the planned tip path
(:mod:`rled_control.viz.planned_path`); without one the page is exactly as before.
It lasts the simulated horizon divided by ``speed``, sampled at ``fps`` frames per second.
For task spaces of fewer than three axes the markers' remaining coordinates are the true
tip's (see :mod:`rled_control.viz.animation`). The viewer is meshcat-python's, patched so
that meshes with several materials render whole (see :mod:`rled_control.viz.viewer_patch`).
"""

from __future__ import annotations

import os
import sys
import time
import webbrowser
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from rled_control.errors import RLEDControlError
from rled_control.viz.animation import (
    Playback,
    ResultLike,
    TipModel,
    arm_from_result,
    believed_kinematics,
    sample_playback,
)
from rled_control.viz.live import (
    HostUnavailableError,
    LiveViewer,
    PortInUseError,
    ServerStartError,
    check_host,
)
from rled_control.viz.meshcat import SceneRecording, html_document, record_scene
from rled_control.viz.planned_path import planned_path_frames, planned_path_of
from rled_control.viz.viewer_patch import ViewerPatchError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.controllers.parts.reference_path import JointTrajectory

__all__ = [
    "BrowserTimeoutError",
    "HostUnavailableError",
    "LiveViewer",
    "Playback",
    "PortInUseError",
    "SceneRecording",
    "ServerStartError",
    "ViewerPatchError",
    "export_html",
    "html",
    "notebook",
    "planned_path_of",
    "play",
    "record",
    "sample_playback",
    "to_html",
]


class BrowserTimeoutError(RLEDControlError, TimeoutError):
    """No browser opened the live viewer in time.

    Attributes:
        url: the page that was served.
        timeout: the time waited [s].
    """

    def __init__(self, url: str, timeout: float) -> None:
        self.url = url
        self.timeout = timeout
        super().__init__(f"no browser opened {url} within {timeout:g} s")


def _title(result: ResultLike, speed: float) -> str:
    name = result.record.name or Path(result.record.arm.urdf_path).stem
    horizon = float(result.t[-1] - result.t[0])
    pace = "real time" if speed == 1.0 else f"speed x{speed:g}"
    return f"{name}: {horizon:g} s simulated, {pace}"


def record(
    result: ResultLike,
    *,
    fps: float = 30.0,
    speed: float = 1.0,
    arm: ArmModel | None = None,
    tip_model: TipModel | None = None,
    planned_path: JointTrajectory | None = None,
) -> SceneRecording:
    """Record ``result`` as meshcat commands (scene, markers, camera, animation).

    Args:
        result: a simulation result.
        fps: animation frames per second of playback.
        speed: speed factor; the animation lasts the horizon divided by it.
        arm: the arm; default rebuilt from ``result.record``.
        tip_model: the believed kinematics h(q, θ); default the kinematic regressor of
            ``arm`` with the result's parameters.
        planned_path: the joint path q_p(τ) the run's controller followed (τ = t - t_0), drawn
            as a ghost arm and its tip path; ``None`` (default): not drawn.

    Raises:
        InvalidParameterError: bad fps/speed, a result inconsistent with the arm, or a
            planned path whose joints are not the arm's.
        MeshNotFoundError: a visual mesh cannot be found (pass the URDF's package dirs).
    """
    arm = arm if arm is not None else arm_from_result(result)
    tip_model = tip_model if tip_model is not None else believed_kinematics(result, arm)
    playback = sample_playback(result, arm, tip_model, fps=fps, speed=speed)
    planned = None if planned_path is None else planned_path_frames(planned_path, arm, playback)
    return record_scene(arm, playback, title=_title(result, float(speed)), planned_path=planned)


def html(
    result: ResultLike,
    *,
    fps: float = 30.0,
    speed: float = 1.0,
    arm: ArmModel | None = None,
    tip_model: TipModel | None = None,
    planned_path: JointTrajectory | None = None,
) -> str:
    """The self-contained HTML page of the playback (see :func:`to_html`)."""
    return html_document(
        record(
            result, fps=fps, speed=speed, arm=arm, tip_model=tip_model, planned_path=planned_path
        )
    )


def to_html(
    result: ResultLike,
    path: str | os.PathLike[str],
    *,
    fps: float = 30.0,
    speed: float = 1.0,
    arm: ArmModel | None = None,
    tip_model: TipModel | None = None,
    planned_path: JointTrajectory | None = None,
) -> Path:
    """Write the playback as one self-contained HTML file; return its path.

    The file embeds the (patched) viewer and every mesh; opened from disk it plays the
    animation with meshcat's play/pause/reset/time controls and loads nothing else.
    Parent folders are created. Arguments as for :func:`record`.
    """
    page = html(
        result, fps=fps, speed=speed, arm=arm, tip_model=tip_model, planned_path=planned_path
    )
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(page, encoding="utf-8")
    return target


#: Same as :func:`to_html` (the name the ``run`` command uses).
export_html = to_html


def notebook(
    result: ResultLike,
    *,
    height: int = 480,
    fps: float = 30.0,
    speed: float = 1.0,
    arm: ArmModel | None = None,
    tip_model: TipModel | None = None,
    planned_path: JointTrajectory | None = None,
) -> Any:
    """The playback embedded inline in a notebook cell (an ``IPython.display.HTML``).

    The page is the one :func:`to_html` writes, in an ``iframe``'s ``srcdoc``: it works with
    no server, and survives in the saved notebook.
    """
    from IPython.display import HTML

    page = html(
        result, fps=fps, speed=speed, arm=arm, tip_model=tip_model, planned_path=planned_path
    )
    escaped = page.replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe srcdoc="{escaped}" style="width: 100%; height: 100%; border: none">'
        "</iframe></div>"
    )


def play(
    result: ResultLike,
    *,
    fps: float = 30.0,
    speed: float = 1.0,
    port: int | None = None,
    host: str = "127.0.0.1",
    open_browser: bool = False,
    once: bool = False,
    browser_timeout: float | None = None,
    arm: ArmModel | None = None,
    tip_model: TipModel | None = None,
    out: TextIO | None = None,
    planned_path: JointTrajectory | None = None,
) -> None:
    """Serve the playback live: start a meshcat server, print its URL, stop it on exit.

    The page plays the animation from its start whenever it is (re)loaded. Without ``once``
    this serves until interrupted (Ctrl-C: ``KeyboardInterrupt`` propagates, after the server
    is stopped). The server is a child process, stopped by its process id on every exit path.

    Args:
        result: a simulation result.
        fps: animation frames per second of playback.
        speed: speed factor; the animation lasts the horizon divided by it.
        arm: the arm; default rebuilt from ``result.record``.
        tip_model: the believed kinematics; default the arm's kinematic regressor.
        port: the web port; ``None``: the first free one from 7000 on (skipped busy ports are
            reported). A busy requested port raises :class:`PortInUseError`.
        host: the address the web port listens on: the loopback one by default (no other
            machine sees the page); ``"0.0.0.0"`` for every IPv4 interface.
        open_browser: also open the page in the default browser.
        once: return after a browser has opened the page and the animation has played once.
        browser_timeout: with ``once``, how long to wait for a browser [s] (``None``: forever).
        out: where the URL is printed (default ``sys.stdout``).
        planned_path: as for :func:`record`.

    Raises:
        HostUnavailableError: nothing can listen on ``host``.
        PortInUseError: ``port`` is taken.
        ServerStartError: the server process did not start.
        BrowserTimeoutError: with ``once``, no browser came within ``browser_timeout``.
    """
    stream = out if out is not None else sys.stdout
    check_host(host)  # before the recording, which can take a while
    recording = record(
        result, fps=fps, speed=speed, arm=arm, tip_model=tip_model, planned_path=planned_path
    )
    with LiveViewer(port=port, host=host, title=recording.title) as viewer:
        if viewer.busy_ports:
            busy = ", ".join(str(p) for p in viewer.busy_ports)
            print(f"port(s) {busy} in use; serving on the next free one", file=stream)
        viewer.load(recording)
        print(
            f"meshcat viewer at {viewer.url} (server pid {viewer.pid}); "
            f"animation {recording.duration:g} s; "
            + ("stops after one playback" if once else "Ctrl-C to stop"),
            file=stream,
            flush=True,
        )
        if open_browser:
            webbrowser.open(viewer.url, new=2)
        if once:
            if not viewer.wait_for_browser(browser_timeout):
                raise BrowserTimeoutError(viewer.url, float(browser_timeout or 0.0))
            time.sleep(recording.duration + 1.0)  # the page plays from its start on load
            return
        while True:
            time.sleep(3600.0)
