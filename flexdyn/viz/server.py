"""A meshcat server that listens on 127.0.0.1 only, and the live viewer that talks to it.

meshcat 0.3.2's ``ZMQWebSocketBridge`` binds its ZeroMQ socket to 127.0.0.1 but starts the web
server with ``Application.listen(port)``, i.e. on every interface (0.0.0.0 and [::]). Here the
bridge's tornado application is replaced by one whose ``listen`` always binds the loopback
address, so the viewer is never reachable from another machine (PLATFORM-FACTS.md, meshcat
0.3.2). The server runs as its own process (``python -m flexdyn.viz.server``) and prints
``zmq_url=...`` and ``web_url=...`` like meshcat's own server; :class:`LiveViewer` starts it and
connects a ``meshcat.Visualizer`` to it.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import io
import os
import selectors
import subprocess
import sys
import time
from collections.abc import Sequence

from flexdyn.errors import OutputError

__all__ = ["HOST", "LiveViewer", "main"]

HOST = "127.0.0.1"
_START_TIMEOUT_S = 20.0


def _bridge_class():  # noqa: ANN202 - imported lazily: tornado/zmq only when serving
    import tornado.web
    from meshcat.servers.zmqserver import (
        VIEWER_HTML,
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        WebSocketHandler,
        ZMQWebSocketBridge,
    )

    class LoopbackApplication(tornado.web.Application):
        def listen(self, port: int, address: str | None = None, **kwargs):  # noqa: ANN003, ANN201
            if address not in (None, "", HOST):
                raise ValueError(f"address: expected {HOST}, got {address!r}")
            return super().listen(port, address=HOST, **kwargs)

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self) -> tornado.web.Application:
            return LoopbackApplication([
                (r"/static/(.*)", StaticFileHandlerNoCache,
                 {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
                (r"/", WebSocketHandler, {"bridge": self}),
            ])

    return LoopbackBridge


def main(argv: Sequence[str] | None = None) -> int:
    """Serve until killed (or for ``--lifetime`` seconds)."""
    parser = argparse.ArgumentParser(prog="python -m flexdyn.viz.server",
                                     description="meshcat server bound to 127.0.0.1")
    parser.add_argument("--port", type=int, default=None,
                        help="web port (default: the first free one from 7000)")
    parser.add_argument("--lifetime", type=float, default=None,
                        help="stop after this many seconds (default: run until killed)")
    args = parser.parse_args(argv)
    bridge = _bridge_class()(host=HOST, port=args.port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    # nothing more goes to the pipe the parent reads: it may exit while we keep serving
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    if args.lifetime is not None:
        bridge.ioloop.call_later(args.lifetime, bridge.ioloop.stop)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
    return 0


class LiveViewer:
    """A loopback meshcat server process plus a connected ``meshcat.Visualizer`` (``vis``).

    Served on 127.0.0.1 only. Attributes: ``url`` (the viewer page), ``zmq_url``, ``pid``,
    ``vis``.

    Parameters
    ----------
    port : int, optional
        Web port (None: the first free one from 7000).
    lifetime : float, optional
        Seconds after which the server stops by itself (None: never).
    detach : bool
        Keep the server running after this Python process exits (``flexdyn view``);
        otherwise it is stopped at exit.
    """

    def __init__(self, port: int | None = None, lifetime: float | None = None,
                 detach: bool = False) -> None:
        import meshcat

        # -P: never put the current directory on sys.path (a source checkout there would
        # shadow the installed package)
        cmd = [sys.executable, "-P", "-u", "-m", "flexdyn.viz.server"]
        if port is not None:
            cmd += ["--port", str(int(port))]
        if lifetime is not None:
            cmd += ["--lifetime", str(float(lifetime))]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        self.pid = self.proc.pid
        lines = self._read_lines(2)
        self.zmq_url = lines["zmq_url"]
        self.url = lines["web_url"]
        if not detach:
            atexit.register(self.close)
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
            self.vis = meshcat.Visualizer(zmq_url=self.zmq_url)

    def _read_lines(self, n: int) -> dict[str, str]:
        out: dict[str, str] = {}
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + _START_TIMEOUT_S
        while len(out) < n:
            if self.proc.poll() is not None or time.monotonic() > deadline:
                err = self.proc.stderr.read().decode(errors="replace") if (
                    self.proc.poll() is not None) else "timeout"
                self.close()
                raise OutputError(f"meshcat server: expected it to start on {HOST}, got "
                                  f"{err.strip().splitlines()[-1] if err.strip() else 'exit'}",
                                  path=HOST, expected="a running server", got=err[-500:])
            if sel.select(timeout=0.1):
                line = self.proc.stdout.readline().decode().strip()
                key, _, value = line.partition("=")
                if key in ("zmq_url", "web_url"):
                    out[key] = value
        sel.close()
        return out

    def close(self) -> None:
        """Stop the server process (idempotent)."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for f in (self.proc.stdout, self.proc.stderr):
            if f is not None:
                f.close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


if __name__ == "__main__":
    raise SystemExit(main())
