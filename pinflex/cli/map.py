"""``pinflex map DIR --grid ... | --platform ... --frame F``: frequency maps over the workspace.

Wired into :mod:`pinflex.cli.main` by :func:`add_map_parser` and :func:`run_map`. Errors a user
can cause print one line on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from pinflex.cli.args import Parser, count, pose_arg
from pinflex.errors import ConfigError, PinflexError
from pinflex.maps.grid import parse_grid
from pinflex.maps.mapping import map as run
from pinflex.maps.result import MapResult
from pinflex.robot.robot import load

log = logging.getLogger("pinflex")

EXAMPLES = """examples:
  pinflex map 2prrr --grid "mot1=-0.2:0.2:21,mot2=-0.2:0.2:21" --out map.csv --plot map.png
  pinflex map 2prrr --platform "x=-0.3:0.3:31,y=1.0:1.6:31" --frame platform --processes 2
  pinflex map 3t1r --grid "mot1=-0.1:0.1:5,mot2=-0.1:0.1:5" --scheduler local --json
grid syntax: NAME=start:stop:count (count values, both ends included) or NAME=value.
An interrupted run continues where it stopped when rerun with the same --out."""


def reduce_arg(args: argparse.Namespace) -> int | bool | None:
    """``--reduce K`` / ``--no-reduce`` as an Options.reduce value (None: the default, auto)."""
    if getattr(args, "no_reduce", False):
        if args.reduce is not None:
            raise PinflexError("--reduce and --no-reduce: give one of them")
        return False
    return None if args.reduce is None else int(args.reduce)


def add_map_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``map`` command to an ``argparse`` subparsers object; returns its parser."""
    m: argparse.ArgumentParser = subparsers.add_parser(
        "map", help="natural frequencies over a grid of poses (workspace map)",
        description="Natural frequencies (and a stiffness entry) at every pose of a grid "
                    "over actuated joints (--grid) or over a frame's placement (--platform).",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    m.add_argument("robot", help="robot directory, URDF file, or bundled robot name")
    g = m.add_mutually_exclusive_group(required=True)
    g.add_argument("--grid", help='actuator grid: "mot1=-0.2:0.2:21,mot2=-0.2:0.2:21"')
    g.add_argument("--platform", help='task-space grid of --frame: "x=-0.1:0.1:41,y=..." '
                                      "(axes x, y, z [m], roll, pitch, yaw [rad])")
    m.add_argument("--frame", help="frame placed by --platform")
    m.add_argument("--pose", help="values of the actuated joints not on --grid: a pose name "
                                  "from flex.toml, or joint=value,joint=value")
    m.add_argument("-n", type=count("-n", 1), default=6, help="modes per pose (default 6)")
    m.add_argument("--formulation", choices=("exact", "condensed"), default="exact")
    m.add_argument("--beam", choices=("euler", "timoshenko"), default=None)
    m.add_argument("--elements", type=count("--elements", 1), default=None,
                   help="elements per flexible link")
    m.add_argument("--reduce", type=count("--reduce", 0), default=None, metavar="K",
                   help="Craig-Bampton reduction of each link to its attachment nodes + K modes "
                        "(default: automatic, with an error bound per mode)")
    m.add_argument("--no-reduce", action="store_true",
                   help="analyse the full mesh as given (no automatic reduction)")
    m.add_argument("--tolerance", type=float, default=None, metavar="REL",
                   help="automatic reduction: bound on each mode's relative frequency error "
                        "against the full mesh (default 1e-4; larger is faster)")
    m.add_argument("--closures", help="robot.yaml (Extended URDF) path")
    m.add_argument("--flex", help="flex.toml path")
    m.add_argument("--package-dir", action="append", metavar="DIR",
                   help="another package directory meshes may come from; repeatable")
    m.add_argument("--stiffness-frame", help="also map the Cartesian stiffness at this frame")
    m.add_argument("--stiffness-entry", default="min",
                   help="min (softest translation, N/m; default), min_rot, or x|y|z|rx|ry|rz "
                        "(a diagonal entry)")
    m.add_argument("--no-track", action="store_true",
                   help="do not follow modes by shape (MAC) across poses")
    m.add_argument("--out", help="write the map as it is computed: FILE.csv or FILE.npz "
                                 "(a rerun continues where it stopped)")
    m.add_argument("--plot", help="heat map of f1 over the grid: FILE.png (or .svg, .pdf)")
    m.add_argument("--plot-mode", type=int, default=1, help="frequency to plot (default 1)")
    m.add_argument("--processes", type=int, default=1, help="worker processes (default 1)")
    m.add_argument("--scheduler", help="run on Dask: 'local' (a LocalCluster) or an address "
                                       "tcp://host:8786")
    m.add_argument("--progress", action="store_true",
                   help="progress bar on stderr even when it is not a terminal")
    m.add_argument("--json", action="store_true", help="one JSON summary object on stdout")
    m.add_argument("-v", "--verbose", action="store_true")
    m.set_defaults(func=run_map)
    return m


def _text(res: MapResult) -> str:
    d = res.to_dict()
    ax = ", ".join(f"{a['name']} {a['start']:g}..{a['stop']:g} [{a['unit']}] x{a['count']}"
                   for a in d["axes"])
    lines = [f"{d['robot']}: map over {ax}: {d['poses']} poses, {d['ok']} analysed, "
             f"{d['failed']} failed ({d['computed']} computed in {d['seconds']:.1f} s)"]
    if d["ok"]:
        def at(p: dict[str, float]) -> str:
            return ", ".join(f"{k}={v:.4g}" for k, v in p.items())

        lines.append(f"f1 from {d['worst']['f1_hz']:.4g} Hz (at {at(d['worst']['pose'])}) "
                     f"to {d['best']['f1_hz']:.4g} Hz (at {at(d['best']['pose'])})")
        if d.get("error_estimate_max") is not None:
            lines.append(f"error bound against the full mesh as given: at most "
                         f"{d['error_estimate_max']:.1e} (relative, per frequency)")
        mm = d["mechanism_modes"]
        lines.append(f"zero-stiffness motions: {mm['min']}" +
                     (f" to {mm['max']}" if mm["max"] != mm["min"] else ""))
        if "stiffness" in d:
            s = d["stiffness"]
            lines.append(f"stiffness ({s['entry']}) from {s['min']:.4g} to {s['max']:.4g}")
    for e in d["errors"][:3]:
        lines.append(f"failed at {e['pose']}: {e['reason']}")
    if d["failed"] > 3:
        lines.append(f"... {d['failed'] - 3} more failed poses (see --out)")
    return "\n".join(lines)


def run_map(args: argparse.Namespace) -> int:
    """Run ``pinflex map`` from parsed arguments; returns the exit status (2 on bad input)."""
    if getattr(args, "verbose", False):
        logging.getLogger("pinflex").setLevel(logging.INFO)
    try:
        if args.grid is not None:
            grid, platform = parse_grid(args.grid, "--grid"), None
            if args.frame is not None:
                raise PinflexError("--frame goes with --platform (for --grid it has no use)")
        else:
            grid, platform = None, parse_grid(args.platform, "--platform")
            if args.frame is None:
                raise PinflexError("--platform needs --frame (the frame whose placement the "
                                   "grid gives)")
        if args.plot is not None and not args.plot.lower().endswith((".png", ".svg", ".pdf")):
            raise PinflexError(f"--plot {args.plot}: the suffix must be .png, .svg or .pdf")
        for opt, path in (("--out", args.out), ("--plot", args.plot)):
            if path is not None and Path(path).is_dir():  # before the map, not after it
                raise ConfigError(f"{opt} {path}: is a directory: give a file name")
        robot = load(args.robot, closures=args.closures, flex=args.flex,
                     package_dir=args.package_dir)
        options = {k: v for k, v in (("beam", args.beam), ("elements", args.elements),
                                     ("reduce", reduce_arg(args)),
                                     ("tolerance", args.tolerance)) if v is not None}
        progress = bool(args.progress) or sys.stderr.isatty()
        res = run(robot, grid=grid, platform=platform, frame=args.frame, n=args.n,
                  pose=pose_arg(args.pose), formulation=args.formulation, options=options,
                  stiffness_frame=args.stiffness_frame, stiffness_entry=args.stiffness_entry,
                  track=not args.no_track, out=args.out, processes=args.processes,
                  scheduler=args.scheduler, progress=progress)
        if args.plot is not None:
            res.plot(args.plot, mode=args.plot_mode)
        if args.json:
            d = res.to_dict()
            d["plot"] = args.plot
            print(json.dumps(d))
        else:
            print(_text(res))
            if args.plot:
                print(f"plot: {args.plot}")
        return 0
    except PinflexError as exc:
        print(f"pinflex: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        out = getattr(args, "out", None)
        hint = (f"; rerun the same command to continue {out}" if out
                else " (use --out FILE.csv to keep partial results)")
        print(f"\npinflex: map interrupted{hint}", file=sys.stderr)
        return 130


def main(argv: list[str] | None = None) -> int:
    """``python -m pinflex.cli.map map DIR ...``: the map command on its own."""
    p = Parser(prog="pinflex")
    sub = p.add_subparsers(dest="command", required=True)
    add_map_parser(sub)
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="pinflex: %(message)s", stream=sys.stderr)
    return run_map(args)


if __name__ == "__main__":
    sys.exit(main())
