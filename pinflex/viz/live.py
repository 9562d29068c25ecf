"""The live viewer: a meshcat server on 127.0.0.1 in a child process, and its client.

The server is :mod:`pinflex.viz.server` (``python -m pinflex.viz.server``); it stops with
its viewer (SIGINT, SIGTERM, SIGHUP, or the viewer's process gone).
"""

from __future__ import annotations

import contextlib
import io
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pinflex.errors import ConfigError, PinflexError
from pinflex.viz.objects import meshcat_module

__all__ = ["LiveServer", "port_free", "run_forever", "serve"]


def port_free(port: int, host: str = "127.0.0.1") -> bool:
    """Tell whether a TCP port can be bound on ``host``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def _suggest(port: int) -> int:
    for p in range(port + 1, min(port + 200, 65536)):
        if port_free(p):
            return p
    return 0


@dataclass
class LiveServer:
    """A meshcat server bound to 127.0.0.1, in a child process.

    Attributes:
        url: the page to open.
        zmq_url: where drawing commands go.
        visualizer: a ``meshcat.Visualizer`` connected to it.
        process: the server process.

    """

    url: str
    zmq_url: str
    visualizer: Any
    process: subprocess.Popen[bytes]

    def close(self) -> None:
        """Stop the server (and wait for it)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(port: int | None = None, timeout: float = 20.0) -> LiveServer:
    """Start a meshcat server that listens on 127.0.0.1 only.

    Args:
        port: web port (default: the first free one from 7000).
        timeout: seconds to wait for the server to start [s].

    Raises:
        ConfigError: the port is in use (suggesting a free one) or out of range.
        MissingExtraError: meshcat is not installed.
        PinflexError: the server did not start.

    """
    mc = meshcat_module()
    if port is not None:
        if not 1 <= port <= 65535:
            raise ConfigError(f"--port {port} is not a TCP port (1 to 65535)")
        if not port_free(port):
            alt = _suggest(port)
            raise ConfigError(f"port {port} on 127.0.0.1 is in use; try --port {alt or port + 1}")
    env = dict(os.environ)
    # the child imports the same pinflex as this process, wherever that came from
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.Popen([sys.executable, "-u", "-m", "pinflex.viz.server", str(port or 0),
                             "--parent", str(os.getpid())],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)
    urls: dict[str, str] = {}
    t0 = time.monotonic()
    if proc.stdout is None:  # pragma: no cover - Popen was given stdout=PIPE
        raise RuntimeError("meshcat server started without a pipe")
    while len(urls) < 2:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        if "=" in line:
            k, v = line.split("=", 1)
            urls[k] = v
        if proc.poll() is not None or time.monotonic() - t0 > timeout:
            err = proc.stderr.read().decode("utf-8", "replace") if proc.stderr else ""
            if proc.poll() is None:
                proc.kill()
            last = (err.strip().splitlines() or ["no output"])[-1]
            if "Address already in use" in err and port is not None:
                alt = _suggest(port)
                raise ConfigError(f"port {port} on 127.0.0.1 is in use; try --port {alt}")
            raise PinflexError(f"the meshcat server did not start: {last}")
    with contextlib.redirect_stdout(io.StringIO()):
        win = mc.visualizer.ViewerWindow(zmq_url=urls["zmq_url"], start_server=False,
                                         server_args=[])
    return LiveServer(urls["web_url"], urls["zmq_url"], mc.Visualizer(window=win), proc)


def run_forever(server: LiveServer) -> Iterator[None]:
    """Yield every half second while the server runs (stop with Ctrl-C)."""
    while server.process.poll() is None:
        time.sleep(0.5)
        yield None
