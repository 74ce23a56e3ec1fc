"""Live playback: the URL printed is served, shows the robot, and no server outlives play.

``play`` runs in-process (in a thread) or as the ``rled-control play`` command (a child
process, to be interrupted or killed). A server process counts as gone when it no longer
exists or is a zombie.
"""

from __future__ import annotations

import io
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.results.result import SimulationResult
from rled_control.viz import LiveViewer, PortInUseError, play
from rled_control.viz.server import DEFAULT_WEB_PORT, port_is_free
from tests.arms import load_arm
from tests.browser import browser, open_viewer, synthetic_result  # noqa: F401 (fixture)

URL_LINE = re.compile(r"meshcat viewer at (?P<url>http://\S+) \(server pid (?P<pid>\d+)\)")


def process_running(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def wait_gone(pid: int, timeout: float = 10.0) -> bool:
    """Wait until process ``pid`` is gone; whether it went within ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while process_running(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


@pytest.fixture(scope="module")
def result() -> SimulationResult:
    arm = load_arm("paper")
    return synthetic_result(arm, np.array([0.2, 1.4]), np.array([0.9, 0.6]), horizon=2.0)


@pytest.fixture(scope="module")
def result_file(result: SimulationResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return result.save(tmp_path_factory.mktemp("live") / "result.npz")


def start_cli_play(result_file: Path, *options: str) -> tuple[subprocess.Popen[str], str, int]:
    """Start ``rled-control play RESULT`` as a child; return it, the URL and server pid."""
    command = [sys.executable, "-m", "rled_control.cli", "play", str(result_file), *options]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert child.stdout is not None
    for line in child.stdout:
        match = URL_LINE.search(line)
        if match:
            return child, match["url"], int(match["pid"])
    child.wait()
    raise AssertionError(f"no URL printed; stderr: {child.stderr.read() if child.stderr else ''}")


@pytest.mark.browser
def test_page_at_the_printed_url_shows_the_robot_and_play_stops_its_server(
    browser: Any,  # noqa: F811
    result: SimulationResult,
) -> None:
    """The page at the URL ``play(once=True)`` prints shows the robot; then the server goes.

    Hiding the robot changes over 1 % of the view; the animation lasts the horizon; once
    ``play`` returns, its server process is gone.
    """
    out = io.StringIO()
    errors: list[BaseException] = []

    def serve() -> None:
        try:
            play(result, once=True, browser_timeout=60.0, out=out)
        except BaseException as error:  # reported below
            errors.append(error)

    thread = threading.Thread(target=serve)
    thread.start()
    deadline = time.monotonic() + 60.0
    while not URL_LINE.search(out.getvalue()) and thread.is_alive():
        assert time.monotonic() < deadline, out.getvalue()
        time.sleep(0.05)
    match = URL_LINE.search(out.getvalue())
    assert match, (out.getvalue(), errors)
    pid = int(match["pid"])
    assert process_running(pid)

    viewer = open_viewer(browser, match["url"])
    assert viewer.errors == [] and viewer.outside() == []
    duration = viewer.page.evaluate("viewer.animator.duration")
    assert duration == pytest.approx(float(result.t[-1] - result.t[0]))
    viewer.seek(0.0)
    area = viewer.canvas().shape[0] * viewer.canvas().shape[1]
    assert viewer.node_pixels(["meshcat", "robot"]) > 0.01 * area
    viewer.page.context.close()

    thread.join(timeout=duration + 30.0)
    assert not thread.is_alive() and errors == []
    assert wait_gone(pid)


def test_interrupted_play_exits_130_and_stops_its_server(result_file: Path) -> None:
    """Ctrl-C (SIGINT) on ``rled-control play`` exits with 130 and stops the server."""
    child, url, pid = start_cli_play(result_file)
    try:
        assert process_running(pid)
        with urllib.request.urlopen(url, timeout=10) as response:
            assert b"MeshCat.Viewer" in response.read()
        child.send_signal(signal.SIGINT)
        assert child.wait(timeout=30) == 130
    finally:
        child.kill()
        child.wait()
    assert wait_gone(pid)


def test_server_exits_when_its_parent_is_killed(result_file: Path) -> None:
    """If ``rled-control play`` is killed outright (SIGKILL), its server exits by itself."""
    child, _, pid = start_cli_play(result_file)
    child.kill()
    child.wait()
    assert wait_gone(pid, timeout=15.0)


def test_busy_port_is_reported_or_skipped() -> None:
    """A busy port is an error when requested, else skipped and reported.

    A requested busy port raises PortInUseError; without a port the busy one is skipped,
    reported, and the URL given is the one really served.
    """
    port = next(
        p for p in range(DEFAULT_WEB_PORT, DEFAULT_WEB_PORT + 100) if port_is_free("127.0.0.1", p)
    )
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as blocker:
        blocker.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as servers bind
        blocker.bind(("127.0.0.1", port))
        blocker.listen()
        with pytest.raises(PortInUseError) as raised:
            LiveViewer(port=port).start()
        assert raised.value.port == port and str(port) in str(raised.value)
        with LiveViewer() as viewer:
            pid = viewer.pid
            assert port in viewer.busy_ports
            served = urllib.parse.urlsplit(viewer.url).port
            assert served is not None and served > port
            with urllib.request.urlopen(viewer.url, timeout=10) as response:
                assert b"MeshCat.Viewer" in response.read()
    assert wait_gone(pid)


def test_cli_play_reports_a_busy_port(result_file: Path) -> None:
    """``rled-control play --port P`` with P taken prints the error and exits with 2."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        port = blocker.getsockname()[1]
        command = [sys.executable, "-m", "rled_control.cli", "play", str(result_file)]
        done = subprocess.run(
            [*command, "--port", str(port)], capture_output=True, text=True, timeout=120
        )
    assert done.returncode == 2
    assert f"port {port} is already in use" in done.stderr
