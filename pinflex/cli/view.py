"""The ``pinflex view`` sub-command: animate a mode live, as a page, or as a picture.

``pinflex view DIR [--pose P] [--mode K] [--amplitude A] [--html FILE] [--png FILE]
[--port N] [--closures F] [--flex F]``

* default: a meshcat server on 127.0.0.1 only; prints the URL and loops until Ctrl-C;
* ``--html FILE``: one self-contained page (works offline), looping;
* ``--png FILE``: a still picture (matplotlib), undeformed ghost and deformed shape.

The main CLI wires it with :func:`add_view_parser` and :func:`run_view`; errors are
:class:`~pinflex.errors.PinflexError` (one line; the CLI prints it and exits with 2).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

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
    v.add_argument("--mode", type=int, default=1, metavar="K", help="mode number (default 1)")
    v.add_argument("--amplitude", type=float, default=None, metavar="A",
                   help="factor on the mass-normalised mode shape (default: the largest "
                        "displacement is about 10%% of the robot's size)")
    v.add_argument("--html", metavar="FILE", help="write a self-contained page that plays the mode")
    v.add_argument("--png", metavar="FILE", help="write a still picture (matplotlib)")
    v.add_argument("--port", type=int, default=None, metavar="N",
                   help="web port of the live viewer on 127.0.0.1 (default: first free from 7000)")
    v.add_argument("--closures", help="robot.yaml (Extended URDF) path")
    v.add_argument("--flex", help="flex.toml path")
    v.add_argument("--frames", type=int, default=24, help=argparse.SUPPRESS)
    v.set_defaults(func=run_view)
    return v


def _pose(text: str | None) -> str | dict[str, float] | None:
    if text is None or "=" not in text:
        return text
    out = {}
    for item in text.split(","):
        k, sep, val = item.partition("=")
        if not sep:
            raise ConfigError(f"--pose: {item!r} is not JOINT=VALUE")
        try:
            out[k.strip()] = float(val)
        except ValueError:
            raise ConfigError(f"--pose: {val!r} (for {k.strip()!r}) is not a number") from None
    return out


def run_view(args: argparse.Namespace) -> int:
    """Run ``pinflex view`` with parsed arguments.

    Returns:
        0 on success (the live viewer returns 0 after Ctrl-C).

    Raises:
        PinflexError: bad input (mode out of range, port in use, ...); MissingExtraError
            when meshcat or matplotlib is not installed.

    """
    import pinflex
    from pinflex.viz import scene as viz
    if args.mode < 1:
        raise ConfigError(f"--mode {args.mode} does not exist: modes are numbered from 1")
    if args.amplitude is not None and not (math.isfinite(args.amplitude) and args.amplitude > 0):
        raise ConfigError(f"--amplitude {args.amplitude} must be a positive number")
    if args.html is None and args.png is None:
        viz._meshcat()  # fail before the analysis if the extra is missing
    robot = pinflex.load(args.robot, closures=args.closures, flex=args.flex)
    res = pinflex.modes(robot, pose=_pose(args.pose), n=max(args.mode, robot.flex.modes))
    frames = viz.mode_frames(res, args.mode, getattr(args, "frames", 24), args.amplitude, robot)
    for w in frames.warnings:
        print(f"pinflex: warning: {w}", file=sys.stderr)
    if args.html is not None or args.png is not None:
        if args.html is not None:
            p = viz.write_html(res, args.mode, args.html, frames=frames)
            print(f"{frames.title}: wrote {p}")
        if args.png is not None:
            p = viz.write_png(res, args.mode, args.png, frames=frames)
            print(f"{frames.title}: wrote {p}")
        return 0
    server = viz.serve(args.port)
    try:
        viz.animate(res, args.mode, server.visualizer, frames=frames)
        print(f"{frames.title}: open {server.url}  (Ctrl-C to stop)", flush=True)
        for _ in viz.run_forever(server):
            pass
        raise ConfigError("the meshcat server stopped unexpectedly")
    except KeyboardInterrupt:
        return 0
    finally:
        server.close()
