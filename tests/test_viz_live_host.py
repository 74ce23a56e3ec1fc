"""The live viewer listens on the loopback address unless another host is asked for.

The real server is started (by :class:`LiveViewer` or by ``rled-control play``); the
addresses its ports are bound to are read from the kernel's socket tables
(``/proc/net/tcp``, ``/proc/net/tcp6``), and where this machine has a non-loopback address
the web port is also dialled there.
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import re
import signal
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from rled_control.cli import main
from rled_control.results.result import SimulationResult
from rled_control.viz import HostUnavailableError, LiveViewer, play
from tests.arms import load_arm
from tests.browser import synthetic_result
from tests.test_viz_live import start_cli_play, wait_gone

LISTEN = "0A"  # TCP_LISTEN in /proc/net/tcp*


def listening_addresses(port: int) -> set[str]:
    """The local addresses of the sockets listening on TCP ``port`` (IPv4 and IPv6)."""
    addresses: set[str] = set()
    for table, family in (("/proc/net/tcp", socket.AF_INET), ("/proc/net/tcp6", socket.AF_INET6)):
        with contextlib.suppress(FileNotFoundError):
            for line in Path(table).read_text().splitlines()[1:]:
                fields = line.split()
                address, port_hex = fields[1].split(":")
                if fields[3] != LISTEN or int(port_hex, 16) != port:
                    continue
                raw = b"".join(
                    bytes.fromhex(address[i : i + 8])[::-1] for i in range(0, len(address), 8)
                )
                addresses.add(socket.inet_ntop(family, raw))
    return addresses


def non_loopback_address() -> str | None:
    """An IPv4 address of this machine other than the loopback one, if it has a route out."""
    for probe in ("203.0.113.1", "192.0.2.1", "10.255.255.1"):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
            try:
                udp.connect((probe, 9))  # a UDP connect sends nothing: it picks the route
            except OSError:
                continue
            address = str(udp.getsockname()[0])
        if not ipaddress.ip_address(address).is_loopback:
            return address
    return None


def can_connect(address: str, port: int) -> bool:
    """Whether a TCP connection to ``address:port`` is accepted."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as client:
        client.settimeout(2.0)
        try:
            client.connect((address, port))
        except OSError:
            return False
    return True


def _port(url: str) -> int:
    match = re.search(r":(\d+)/", url)
    assert match is not None, url
    return int(match[1])


def test_by_default_the_web_port_listens_on_loopback_only() -> None:
    """Web and ZeroMQ ports are bound to 127.0.0.1 alone; another address is refused."""
    with LiveViewer() as viewer:
        web, zmq = _port(viewer.url), _port(viewer.zmq_url + "/")
        assert listening_addresses(web) == {"127.0.0.1"}
        assert listening_addresses(zmq) == {"127.0.0.1"}
        assert can_connect("127.0.0.1", web)
        other = non_loopback_address()
        if other is not None:
            assert not can_connect(other, web)
    assert wait_gone(viewer.pid)


def test_host_0000_serves_every_interface_and_keeps_commands_local() -> None:
    """With host 0.0.0.0 the page is served on another address too; ZeroMQ stays on loopback."""
    with LiveViewer(host="0.0.0.0") as viewer:
        web, zmq = _port(viewer.url), _port(viewer.zmq_url + "/")
        assert viewer.url.startswith("http://127.0.0.1:")
        assert listening_addresses(web) == {"0.0.0.0"}
        assert listening_addresses(zmq) == {"127.0.0.1"}
        other = non_loopback_address()
        if other is not None:
            with urllib.request.urlopen(f"http://{other}:{web}/static/", timeout=10) as page:
                assert page.status == 200 and b"MeshCat.Viewer" in page.read()
    assert wait_gone(viewer.pid)


@pytest.fixture(scope="module")
def result() -> SimulationResult:
    arm = load_arm("paper")
    return synthetic_result(arm, np.array([0.2, 1.4]), np.array([0.9, 0.6]), horizon=1.0)


@pytest.fixture(scope="module")
def result_file(result: SimulationResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return result.save(tmp_path_factory.mktemp("host") / "result.npz")


@pytest.mark.slow
def test_play_command_with_host_0000_binds_every_interface(result_file: Path) -> None:
    """``rled-control play --host 0.0.0.0`` listens on 0.0.0.0 (the API's default is above)."""
    child, url, server_pid = start_cli_play(result_file, "--host", "0.0.0.0")
    try:
        assert listening_addresses(_port(url)) == {"0.0.0.0"}
    finally:
        child.send_signal(signal.SIGINT)
        child.wait(timeout=30)
    assert wait_gone(server_pid)


def test_an_address_of_no_interface_is_a_usage_error(
    result: SimulationResult, result_file: Path
) -> None:
    """A host nothing can listen on: exit 2 from the command, the error from the API."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["play", str(result_file), "--host", "192.0.2.254"])
    assert code == 2
    assert "192.0.2.254" in err.getvalue() and "Traceback" not in err.getvalue()
    with pytest.raises(HostUnavailableError, match="127.0.0.1") as caught:
        play(result, host="192.0.2.254", once=True, out=io.StringIO())
    assert caught.value.host == "192.0.2.254"
    assert isinstance(caught.value, ValueError)


def test_server_module_listens_on_loopback_by_default() -> None:
    """``python -m rled_control.viz.server`` without ``--host`` binds 127.0.0.1 alone."""
    command = [sys.executable, "-m", "rled_control.viz.server", "--port", "0"]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert child.stdout is not None
        line = ""
        while not line.startswith("web_url="):
            line = child.stdout.readline()
            assert line, "the server exited before printing its URL"
        assert listening_addresses(_port(line.strip())) == {"127.0.0.1"}
    finally:
        child.terminate()
        child.wait(timeout=10)
