"""Live playback: a meshcat server this process starts, feeds and stops, by its process id.

:class:`LiveViewer` starts :mod:`rled_control.viz.server` as a child process (in its own
session, so a terminal's Ctrl-C reaches only this process, which then stops the server
itself), reads the URL the server really listens on, sends it a
:class:`~rled_control.viz.meshcat.SceneRecording` over ZeroMQ, and on :meth:`LiveViewer.close`
(or leaving the ``with`` block, whatever the reason) terminates that process, then kills it
if it has not exited within a few seconds. The server also exits by itself when its parent
is gone.
"""

from __future__ import annotations

import os
import selectors
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Any

from rled_control.errors import RLEDControlError
from rled_control.viz.meshcat import SceneRecording
from rled_control.viz.server import EXIT_PORT_BUSY, host_error

#: Seconds allowed for the server to print its URLs.
STARTUP_TIMEOUT = 30.0
#: Seconds allowed for the server to exit after SIGTERM, before SIGKILL.
SHUTDOWN_TIMEOUT = 5.0


class PortInUseError(RLEDControlError, OSError):
    """The requested web port is taken by another process.

    Attributes:
        port: the port requested.
    """

    def __init__(self, port: int) -> None:
        self.port = port
        super().__init__(
            f"port {port} is already in use; choose another with --port, or omit --port "
            "to use the first free port from 7000 on"
        )


class HostUnavailableError(RLEDControlError, ValueError):
    """The web port cannot listen on the address asked for.

    Attributes:
        host: the address.
        reason: the system's reason.
    """

    def __init__(self, host: str, reason: str) -> None:
        self.host = host
        self.reason = reason
        super().__init__(
            f"cannot serve the viewer on host {host!r}: {reason}. Use 127.0.0.1 (this machine "
            "only, the default), 0.0.0.0 (every IPv4 interface: other hosts see the page) or "
            "an address of one of this machine's interfaces"
        )


def check_host(host: str) -> None:
    """Raise :class:`HostUnavailableError` if no server can listen on ``host``."""
    reason = host_error(host)
    if reason is not None:
        raise HostUnavailableError(host, reason)


class ServerStartError(RLEDControlError, RuntimeError):
    """The meshcat server process did not start; carries its exit code and log."""

    def __init__(self, reason: str, returncode: int | None, log: str) -> None:
        self.returncode = returncode
        self.log = log
        super().__init__(f"the meshcat server did not start: {reason}. Its log:\n{log[-2000:]}")


class LiveViewer:
    """A meshcat server child process serving the patched viewer.

    Use as a context manager::

        with LiveViewer() as viewer:
            print(viewer.url)
            viewer.load(recording)
            ...

    Attributes:
        url: the page to open (``http://HOST:PORT/static/``, the port really used; the
            loopback address when the host is every interface).
        zmq_url: where scene commands are sent.
        pid: the server's process id.
        busy_ports: ports found in use and skipped before :attr:`url`'s.
    """

    def __init__(
        self, port: int | None = None, host: str = "127.0.0.1", title: str = "rled-control"
    ) -> None:
        """Prepare a server on ``port`` (``None``: the first free one from 7000 on).

        The web port listens on ``host`` only: by default the loopback address, so that no
        other machine can load the page; ``"0.0.0.0"`` serves every IPv4 interface. The ZeroMQ
        port scene commands are sent to listens on ``127.0.0.1`` whatever ``host`` is.
        """
        self._port = port
        self._host = host
        self._title = title
        self._process: subprocess.Popen[bytes] | None = None
        self._log: Path | None = None
        self._socket: Any = None
        self.url = ""
        self.zmq_url = ""
        self.pid = -1
        self.busy_ports: tuple[int, ...] = ()

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> LiveViewer:
        """Start the server and wait for its URLs.

        Raises:
            HostUnavailableError: nothing can listen on the host asked for.
            PortInUseError: the requested port is in use.
            ServerStartError: the server exited or stayed silent.
        """
        check_host(self._host)
        descriptor, log_name = tempfile.mkstemp(prefix="rled-meshcat-", suffix=".log")
        os.close(descriptor)
        self._log = Path(log_name)
        command = [
            sys.executable,
            "-m",
            "rled_control.viz.server",
            "--host",
            self._host,
            "--port",
            str(self._port or 0),
            "--parent-pid",
            str(os.getpid()),
            "--title",
            self._title,
        ]
        env = dict(os.environ)
        package_root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_root, env.get("PYTHONPATH")]))
        with self._log.open("ab") as log:  # appended to, so reading it never races
            self._process = subprocess.Popen(
                command,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=log,
                env=env,
                start_new_session=True,
            )
        self.pid = self._process.pid
        try:
            self._read_urls()
        except BaseException:
            self.close()
            raise
        return self

    def _read_urls(self) -> None:
        process = self._process
        if process is None or process.stdout is None:
            raise RuntimeError("LiveViewer._read_urls() before start()")
        busy: list[int] = []
        deadline = time.monotonic() + STARTUP_TIMEOUT
        selector = selectors.DefaultSelector()
        selector.register(process.stdout, selectors.EVENT_READ)
        buffer = b""
        try:
            while not self.url:
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    raise ServerStartError("no URL within the timeout", None, self.log())
                if not selector.select(timeout=min(remaining, 0.5)):
                    if process.poll() is not None:
                        break
                    continue
                chunk = os.read(process.stdout.fileno(), 4096)
                if not chunk:
                    break
                buffer += chunk
                *lines, buffer = buffer.split(b"\n")
                for raw in lines:
                    key, _, value = raw.decode("utf-8", "replace").strip().partition("=")
                    if key == "busy_port":
                        busy.append(int(value))
                    elif key == "zmq_url":
                        self.zmq_url = value
                    elif key == "web_url":
                        self.url = value
        finally:
            selector.close()
        self.busy_ports = tuple(busy)
        if not self.url:
            returncode = process.wait(timeout=SHUTDOWN_TIMEOUT)
            if returncode == EXIT_PORT_BUSY and self._port:
                raise PortInUseError(self._port)
            raise ServerStartError("it exited before printing its URL", returncode, self.log())

    def close(self) -> None:
        """Stop the server process (by its id) and release the connection; idempotent."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
        process, self._process = self._process, None
        if process is not None:
            if process.poll() is None:
                process.terminate()
                try:
                    process.wait(timeout=SHUTDOWN_TIMEOUT)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
            if process.stdout is not None:
                process.stdout.close()
        if self._log is not None:
            self._log.unlink(missing_ok=True)
            self._log = None

    def __enter__(self) -> LiveViewer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self._process is not None and self._process.poll() is None

    def log(self) -> str:
        """What the server wrote on stderr so far."""
        if self._log is None or not self._log.exists():
            return ""
        return self._log.read_text(encoding="utf-8", errors="replace")

    # ------------------------------------------------------------------ scene
    def _request(self, frames: list[bytes], timeout: float = 30.0) -> bytes:
        import zmq

        if self._socket is None:
            self._socket = zmq.Context.instance().socket(zmq.REQ)
            self._socket.connect(self.zmq_url)
        self._socket.send_multipart(frames)
        if not self._socket.poll(timeout * 1000.0):
            raise ServerStartError("the server stopped answering", None, self.log())
        return bytes(self._socket.recv())

    def load(self, recording: SceneRecording) -> None:
        """Send the scene (objects, transforms, then the animation) to the server."""
        for command in recording.commands:
            self._request(
                [command.type.encode("utf-8"), command.path.encode("utf-8"), command.data]
            )

    def wait_for_browser(self, timeout: float | None = None) -> bool:
        """Block until a browser has the page open; ``False`` if ``timeout`` [s] passed first.

        After a timeout the server still owes that answer, so send nothing more: close.
        """
        import zmq

        if self._socket is None:
            self._socket = zmq.Context.instance().socket(zmq.REQ)
            self._socket.connect(self.zmq_url)
        self._socket.send(b"wait")
        if self._socket.poll(None if timeout is None else timeout * 1000.0):
            self._socket.recv()
            return True
        self._socket.close(linger=0)
        self._socket = None
        return False
