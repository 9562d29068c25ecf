"""The live viewer's meshcat server, bound to 127.0.0.1 only.

Run as ``python -m pinflex.viz.server [PORT] [--parent PID]`` (what
:func:`pinflex.viz.live.serve` does): prints ``zmq_url=...`` and ``web_url=...`` on
stdout, then serves until SIGINT, SIGTERM or SIGHUP, or until the process ``PID`` (the
viewer that started it) is gone, so that it never outlives its viewer holding the port.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from types import FrameType
from typing import Any

PARENT_POLL_S = 0.5  # [s] how often the server checks that its viewer still runs


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _bridge(port: int | None) -> Any:
    import tornado.web
    from meshcat.servers import zmqserver as z

    class App(tornado.web.Application):
        def listen(self, port: int, address: str | None = None, **kw: Any) -> Any:
            return super().listen(port, address="127.0.0.1", **kw)

    class Bridge(z.ZMQWebSocketBridge):
        def make_app(self) -> App:
            return App([(r"/static/(.*)", z.StaticFileHandlerNoCache,
                         {"path": z.VIEWER_ROOT, "default_filename": z.VIEWER_HTML}),
                        (r"/", z.WebSocketHandler, {"bridge": self})])

    return Bridge(host="127.0.0.1", port=port)


def _stop(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def _watch(pid: int) -> None:
    while _alive(pid) and os.getppid() == pid:
        time.sleep(PARENT_POLL_S)
    os.kill(os.getpid(), signal.SIGTERM)


def main(argv: list[str] | None = None) -> int:
    """Start the server; return 0 when stopped by a signal or by its viewer's end."""
    p = argparse.ArgumentParser(prog="python -m pinflex.viz.server")
    p.add_argument("port", nargs="?", type=int, default=0, help="web port (0: first free)")
    p.add_argument("--parent", type=int, default=None, help="stop when this process ends")
    args = p.parse_args(argv)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _stop)
    bridge = _bridge(args.port or None)
    print("zmq_url=" + bridge.zmq_url, flush=True)
    print("web_url=" + bridge.web_url, flush=True)
    if args.parent:
        threading.Thread(target=_watch, args=(args.parent,), daemon=True).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
