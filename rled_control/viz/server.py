"""The meshcat server process of live playback: ``python -m rled_control.viz.server``.

It is meshcat-python's own ZeroMQ-to-WebSocket bridge with three changes:

- the page it serves at ``/static/`` is :func:`rled_control.viz.meshcat.html_document` in
  live mode (the patched viewer, see :mod:`rled_control.viz.viewer_patch`, and the legend);
- a browser that connects receives the scene with the animation last, after the objects the
  animation moves (meshcat's tree walk sends the root's animation first, and the viewer binds
  an animation to the objects that exist when it arrives);
- the web port listens on ``--host`` only (default ``127.0.0.1``: this machine alone; meshcat's
  bridge listens on every interface), and the ZeroMQ port that takes scene commands always on
  ``127.0.0.1``;
- the web port is chosen here: ``--port P`` or, with ``--port 0``, the first free port from
  7000 on. A busy requested port exits with code :data:`EXIT_PORT_BUSY`; busy ports skipped are
  reported as ``busy_port=P`` lines. Then it prints ``zmq_url=...`` and ``web_url=...`` (the URL
  really listened on) on stdout, one per line, and serves until terminated or until the process
  ``--parent-pid`` is gone (so that it never outlives the command that started it).
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
from collections.abc import Sequence
from typing import Any

#: Exit code when the requested web port is in use.
EXIT_PORT_BUSY = 3
#: First web port tried when none is requested (meshcat's default).
DEFAULT_WEB_PORT = 7000
#: How many ports are tried from :data:`DEFAULT_WEB_PORT` on.
PORT_ATTEMPTS = 100


#: Where the ZeroMQ command port listens (whatever ``--host`` is: only this machine feeds it).
ZMQ_HOST = "127.0.0.1"
#: Addresses that mean "every interface"; the URL printed for them names the loopback one.
WILDCARD_HOSTS = frozenset({"0.0.0.0", "::", ""})


def _bind(host: str, port: int) -> None:
    """Bind (and release) a TCP socket on ``host:port`` as tornado would; ``OSError`` if not."""
    family, kind, proto, _, address = socket.getaddrinfo(
        host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
    )[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        probe.bind(address)


def port_is_free(host: str, port: int) -> bool:
    """Whether a TCP server could listen on ``host:port`` now (as tornado would bind it)."""
    try:
        _bind(host, port)
    except OSError:
        return False
    return True


def host_error(host: str) -> str | None:
    """Why a server cannot listen on ``host`` (any port), or ``None`` if it can."""
    try:
        _bind(host, 0)
    except OSError as error:  # socket.gaierror included
        return error.strerror or str(error)
    return None


def web_url(host: str, port: int) -> str:
    """The page's URL for a server listening on ``host:port`` (loopback for a wildcard)."""
    name = "127.0.0.1" if host in WILDCARD_HOSTS else host
    if ":" in name:
        name = f"[{name}]"
    return f"http://{name}:{port}/static/"


def _parent_alive(parent_pid: int) -> bool:
    return os.getppid() == parent_pid


def main(argv: Sequence[str] | None = None) -> int:
    """Run the server (see the module docstring); return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--host", default="127.0.0.1", help="address the web port listens on")
    parser.add_argument("--port", type=int, default=0, help="web port; 0: first free from 7000")
    parser.add_argument("--parent-pid", type=int, default=None)
    parser.add_argument("--title", default="rled-control live playback")
    args = parser.parse_args(argv)

    if args.port:
        if not port_is_free(args.host, args.port):
            print(f"busy_port={args.port}", flush=True)
            return EXIT_PORT_BUSY
        port = args.port
    else:
        for port in range(DEFAULT_WEB_PORT, DEFAULT_WEB_PORT + PORT_ATTEMPTS):
            if port_is_free(args.host, port):
                break
            print(f"busy_port={port}", flush=True)
        else:
            return EXIT_PORT_BUSY

    import tornado.ioloop
    import tornado.web
    from meshcat.servers import zmqserver
    from meshcat.servers.tree import walk

    from rled_control.viz.meshcat import html_document

    page = html_document(None, title=args.title, connect=True)

    class PageHandler(tornado.web.RequestHandler):
        def get(self, *_: Any) -> None:
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store")
            self.write(page)

    web_host = args.host

    class Application(tornado.web.Application):
        """Listens on ``--host`` only (meshcat's bridge calls ``listen(port)``: every address)."""

        def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:
            return super().listen(port, address=web_host, **kwargs)

    class Bridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self) -> tornado.web.Application:
            return Application(
                [
                    (r"/static/?", PageHandler),
                    (r"/static/index.html", PageHandler),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

        def send_scene(self, websocket: Any) -> None:
            animations = []
            for node in walk(self.tree):
                if node.object is not None:
                    websocket.write_message(node.object, binary=True)
                for prop in node.properties:
                    websocket.write_message(prop, binary=True)
                if node.transform is not None:
                    websocket.write_message(node.transform, binary=True)
                if node.animation is not None:
                    animations.append(node.animation)
            for animation in animations:
                websocket.write_message(animation, binary=True)

    try:
        bridge = Bridge(host=ZMQ_HOST, port=port)
    except OSError:
        print(f"busy_port={port}", flush=True)
        return EXIT_PORT_BUSY
    bridge.web_url = web_url(args.host, port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    sys.stdout = sys.stderr  # nobody reads stdout from here on

    if args.parent_pid is not None:
        loop = tornado.ioloop.IOLoop.current()

        def check_parent() -> None:
            if not _parent_alive(args.parent_pid):
                loop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, 500).start()
    bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
