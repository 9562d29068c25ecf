"""The ``pinflex view`` sub-command: animate modes live, as a page, or as a picture.

``pinflex view DIR [--pose P] [--mode K | -n N | --modes K,K,..] [--amplitude A]
[--html FILE] [--png FILE] [--camera VIEW] [--color urdf|displacement] [--port N]
[--closures F] [--flex F]``

* default: a meshcat server on 127.0.0.1 only; prints the URL and loops until Ctrl-C,
  SIGTERM or SIGHUP (the server is stopped with the viewer);
* ``--html FILE``: one self-contained page (works offline), looping; without ``--mode``
  one page for all N modes (a list; a click plays one; ``FILE#mode=K`` opens mode K);
* ``--png FILE``: a still picture (matplotlib); with ``-n N`` or ``--modes`` and no
  ``--mode``, a grid of those modes.

The main CLI wires it with :func:`add_view_parser` and :func:`run_view`; errors are
:class:`~pinflex.errors.PinflexError` (one line; the CLI prints it and exits with 2).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
from collections.abc import Iterator
from types import FrameType
from typing import Any

from pinflex.cli.args import pose_arg
from pinflex.errors import ConfigError


def add_view_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``view`` sub-command to an ``argparse`` sub-parsers object.

    Args:
        subparsers: the object returned by ``ArgumentParser.add_subparsers()``.

    Returns:
        The new sub-parser (its ``func`` default is :func:`run_view`).

    """
    v = subparsers.add_parser(
        "view", help="animate a mode on the robot's geometry (meshcat, HTML page, PNG)",
        description="Animate mode K on the robot's own geometry, flexible links bent. Default: "
                    "a meshcat server on 127.0.0.1 (Ctrl-C to stop); --html and --png write "
                    "files instead.")
    v.add_argument("robot", help="robot directory, URDF file, or bundled robot name")
    v.add_argument("--pose", help="pose name from flex.toml, or joint=value,joint=value")
    v.add_argument("--mode", type=int, default=None, metavar="K",
                   help="mode number (default: 1 live and for --png; every mode on one "
                        "--html page)")
    v.add_argument("-n", "--n", dest="n", type=int, default=None, metavar="N",
                   help="number of modes on the all-modes page or the --png grid "
                        "(default: flex.toml's [analysis] modes)")
    v.add_argument("--modes", default=None, metavar="K,K,...",
                   help="the modes to show on the page or in the --png grid, e.g. 1,2,3")
    v.add_argument("--camera", default=None, metavar="VIEW",
                   help="view: auto (default: oblique, the mechanism's plane and the mode's "
                        "largest motion), iso, front, top, side, or AZIMUTH,ELEVATION [deg]")
    v.add_argument("--color", "--colour", dest="color", default="urdf",
                   choices=["urdf", "displacement"],
                   help="urdf: the URDF's colours (default); displacement: blue (still) to "
                        "red (moving most)")
    v.add_argument("--amplitude", type=float, default=None, metavar="A",
                   help="factor on the mass-normalised mode shape (default: the largest "
                        "displacement is about 10%% of the robot's size)")
    v.add_argument("--html", metavar="FILE", help="write a self-contained page that plays the mode")
    v.add_argument("--png", metavar="FILE", help="write a still picture (matplotlib)")
    v.add_argument("--port", type=int, default=None, metavar="N",
                   help="web port of the live viewer on 127.0.0.1 (default: first free from 7000)")
    v.add_argument("--closures", help="robot.yaml (Extended URDF) path")
    v.add_argument("--flex", help="flex.toml path")
    v.add_argument("--package-dir", action="append", metavar="DIR",
                   help="another package directory meshes may come from; repeatable")
    v.add_argument("--frames", type=int, default=24, help=argparse.SUPPRESS)
    v.set_defaults(func=run_view)
    return v


def _mode_list(args: argparse.Namespace) -> list[int] | None:
    """The modes asked for with --modes or -n (None: not asked)."""
    if args.modes is not None:
        out = []
        for item in str(args.modes).split(","):
            try:
                k = int(item)
            except ValueError:
                raise ConfigError(f"--modes: {item!r} is not a mode number (e.g. --modes 1,2,3)"
                                  ) from None
            if k < 1:
                raise ConfigError(f"--modes: mode {k} does not exist: modes are numbered from 1")
            out.append(k)
        return out
    if args.n is not None:
        if args.n < 1:
            raise ConfigError(f"-n {args.n}: the number of modes must be a whole number >= 1")
        return list(range(1, args.n + 1))
    return None


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def _stop_on_signals() -> Iterator[None]:
    """Treat SIGTERM and SIGHUP (kill, timeout, systemd, a closed terminal) like Ctrl-C."""
    sigs = [signal.SIGTERM] + ([signal.SIGHUP] if hasattr(signal, "SIGHUP") else [])
    old = {s: signal.signal(s, _raise_interrupt) for s in sigs}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def run_view(args: argparse.Namespace) -> int:
    """Run ``pinflex view`` with parsed arguments.

    Returns:
        0 on success (the live viewer returns 0 after Ctrl-C, SIGTERM or SIGHUP).

    Raises:
        PinflexError: bad input (mode out of range, port in use, ...); MissingExtraError
            when meshcat or matplotlib is not installed.

    """
    import pinflex
    from pinflex.viz import live, page, scene, still
    from pinflex.viz.camera import parse_camera
    from pinflex.viz.frames import mode_frames
    from pinflex.viz.objects import meshcat_module

    if args.mode is not None and args.mode < 1:
        raise ConfigError(f"--mode {args.mode} does not exist: modes are numbered from 1")
    if args.amplitude is not None and not (math.isfinite(args.amplitude) and args.amplitude > 0):
        raise ConfigError(f"--amplitude {args.amplitude} must be a positive number")
    parse_camera(args.camera)  # a bad --camera fails before the analysis
    listed = _mode_list(args)
    if args.html is None and args.png is None:
        meshcat_module()  # fail before the analysis if the extra is missing
    robot = pinflex.load(args.robot, closures=args.closures, flex=args.flex,
                         package_dir=args.package_dir)
    if args.mode is not None:
        listed_html = listed_png = [args.mode]
    else:
        listed_html = listed or list(range(1, robot.flex.modes + 1))
        listed_png = listed or [1]
    need = max([*(listed_html if args.html else []), *(listed_png if args.png else []),
                args.mode or 1])
    res = pinflex.modes(robot, pose=pose_arg(args.pose), n=max(need, robot.flex.modes))
    n_frames = getattr(args, "frames", 24)
    cache: dict[int, Any] = {}

    def frames(k: int) -> Any:
        if k not in cache:
            cache[k] = mode_frames(res, k, n_frames, args.amplitude, robot)
            for w in cache[k].warnings:
                print(f"pinflex: warning: {w}", file=sys.stderr)
        return cache[k]

    opts = {"camera": args.camera, "colour": args.color}
    if args.html is not None or args.png is not None:
        if args.html is not None:
            if args.mode is not None:
                f = frames(args.mode)
                p = page.write_html(res, args.mode, args.html, frames=f, **opts)
                print(f"{f.title}: wrote {p}")
            else:
                fs = {k: frames(k) for k in listed_html}
                p = page.write_modes_html(res, args.html, listed_html, frames=fs, **opts)
                print(f"{res.robot}: modes {listed_html[0]} to {listed_html[-1]} on one page: "
                      f"wrote {p} (open {p.name}#mode=K for mode K)")
        if args.png is not None:
            fs = {k: frames(k) for k in listed_png}
            mode: int | list[int] = listed_png[0] if len(listed_png) == 1 else listed_png
            p = still.write_png(res, mode, args.png, frames=fs, **opts)
            what = fs[listed_png[0]].title if len(listed_png) == 1 else (
                f"{res.robot}: modes {', '.join(map(str, listed_png))}")
            print(f"{what}: wrote {p}")
        return 0
    k = args.mode or 1
    f = frames(k)
    with _stop_on_signals():
        server = live.serve(args.port)
        try:
            scene.animate(res, k, server.visualizer, frames=f, **opts)
            print(f"{f.title}: open {server.url}  (Ctrl-C to stop)", flush=True)
            for _ in live.run_forever(server):
                pass
            raise ConfigError("the meshcat server stopped unexpectedly")
        except KeyboardInterrupt:
            return 0
        finally:
            server.close()
