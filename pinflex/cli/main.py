"""The ``pinflex`` command: ``pinflex modes DIR``, ``pinflex robots``.

Errors a user can cause print one line on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import gc
import json
import logging
import sys
from collections.abc import Sequence

from pinflex import __version__
from pinflex.cli.args import Parser, count, pose_arg, setup_logging, stiffness_pairs, value_pairs
from pinflex.cli.check import add_check_parser
from pinflex.cli.map import add_map_parser, reduce_arg
from pinflex.cli.view import add_view_parser
from pinflex.errors import PinflexError
from pinflex.results import ModalResult

log = logging.getLogger("pinflex")


def _parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="pinflex",
        description="Natural frequencies and modes of parallel robots with flexible links.",
    )
    p.add_argument("--version", action="version", version=f"pinflex {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    m = sub.add_parser("modes", help="natural frequencies and modes at a pose")
    m.add_argument("robot", help="robot directory, URDF file, or bundled robot name")
    _pose_args(m)
    m.add_argument("-n", type=count("-n", 1), default=None,
                   help="number of modes (default: flex.toml, 10)")
    m.add_argument("--formulation", choices=("exact", "condensed"), default="exact")
    m.add_argument("--beam", choices=("euler", "timoshenko", "continuous"), default=None)
    m.add_argument("--reduce", type=count("--reduce", 0), default=None, metavar="K",
                   help="Craig-Bampton reduction of each link to its attachment nodes + K modes "
                        "(default: automatic, with an error bound per mode)")
    m.add_argument("--no-reduce", action="store_true",
                   help="analyse the full mesh as given (no automatic reduction)")
    m.add_argument("--tolerance", type=float, default=None, metavar="REL",
                   help="automatic reduction: bound on each mode's relative frequency error "
                        "against the full mesh (default 1e-4; larger is faster)")
    m.add_argument("--elements", type=count("--elements", 1), default=None,
                   help="elements per flexible link")
    m.add_argument("--lumped", action="store_true", help="lumped beam mass")
    m.add_argument("--closures", help="robot.yaml (Extended URDF) path")
    m.add_argument("--flex", help="flex.toml path")
    m.add_argument("--package-dir", action="append", metavar="DIR",
                   help="another package directory meshes may come from; repeatable")
    m.add_argument("--stiffness", action="append", default=[], metavar="JOINT=K",
                   help="joint or actuator stiffness [N/m or N m/rad] (0: free) or "
                        "JOINT=locked; repeatable")
    m.add_argument("--json", action="store_true", help="one JSON object on stdout")
    m.add_argument("-v", "--verbose", action="store_true")
    st = sub.add_parser("stiffness", help="Cartesian stiffness of a frame at a pose")
    st.add_argument("robot", help="robot directory, URDF file, or bundled robot name")
    st.add_argument("--frame", required=True, help="frame (link, joint or fixed-joint name)")
    _pose_args(st)
    st.add_argument("--wrench", help="fx,fy,fz,mx,my,mz [N, N m] in the frame's axes: "
                    "print the deflection")
    st.add_argument("--formulation", choices=("exact", "condensed"), default="exact")
    st.add_argument("--beam", choices=("euler", "timoshenko"), default=None)
    st.add_argument("--elements", type=count("--elements", 1), default=None)
    st.add_argument("--closures", help="robot.yaml (Extended URDF) path")
    st.add_argument("--flex", help="flex.toml path")
    st.add_argument("--package-dir", action="append", metavar="DIR",
                    help="another package directory meshes may come from; repeatable")
    st.add_argument("--stiffness", action="append", default=[], metavar="JOINT=K",
                    help="JOINT=K [N/m or N m/rad] (0: free) or JOINT=locked; repeatable")
    st.add_argument("--json", action="store_true")
    se = sub.add_parser("superelement", help="reduce a flexible link to a super-element file")
    se.add_argument("robot", help="robot directory, URDF file, or bundled robot name")
    se.add_argument("--link", required=True, help="the flexible link to reduce")
    se.add_argument("--method", choices=("guyan", "craig-bampton"), default="guyan")
    se.add_argument("--modes", type=count("--modes", 0), default=0,
                    help="Craig-Bampton modes kept")
    se.add_argument("--elements", type=count("--elements", 1), default=20,
                    help="elements of the detailed mesh")
    se.add_argument("--out", required=True, help=".npz, .mtx (pair) or .pch (DMIG)")
    se.add_argument("--closures", help="robot.yaml (Extended URDF) path")
    se.add_argument("--flex", help="flex.toml path")
    se.add_argument("--package-dir", action="append", metavar="DIR",
                    help="another package directory meshes may come from; repeatable")
    sub.add_parser("robots", help="list the bundled robots")
    add_view_parser(sub)  # pinflex view (meshcat needed only when it runs)
    add_map_parser(sub)  # pinflex map
    add_check_parser(sub)  # pinflex check
    return p


def _pose_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pose", help="pose name from flex.toml, or joint=value,joint=value")
    p.add_argument("--target", metavar="FRAME:x=..,y=..",
                   help="pose by a frame's world placement (x y z [m], roll pitch yaw [rad])")


def _pose(args: argparse.Namespace) -> object:
    from pinflex.robot.pose import Target

    if getattr(args, "target", None):
        if ":" not in args.target:
            raise PinflexError(f"--target {args.target!r}: give FRAME:x=..,y=..")
        frame, vals = args.target.split(":", 1)
        return Target(frame.strip(), value_pairs(vals, "--target"))
    return pose_arg(args.pose)


def _table(res: ModalResult) -> str:
    lines = [
        f"{res.robot}  pose {res.pose}  formulation {res.formulation}  {res.dofs} DOFs",
        f"{'mode':>4}  {'freq [Hz]':>11}  {'strain energy':<34} kinetic energy",
    ]
    for i, f in enumerate(res.frequencies_hz):
        def top(d: dict[str, float]) -> str:
            items = sorted(d.items(), key=lambda kv: -kv[1])[:2]
            return ", ".join(f"{k} {100 * v:.0f}%" for k, v in items if v >= 0.005)

        lines.append(f"{i + 1:>4}  {f:>11.4g}  {top(res.strain_energy[i]):<34} "
                     f"{top(res.kinetic_energy[i])}")
    if res.mechanisms:
        lines.append(f"{len(res.mechanisms)} zero-stiffness motion(s), not listed above")
    bound = float(res.error_estimate.max(initial=0.0)) if res.error_estimate is not None else 0.0
    if bound > 0.0:  # a reduced model (the full mesh's bound is 0)
        lines.append(f"frequencies within {bound:.1e} (relative) of the full mesh as given; "
                     f"per mode: --json")
    return "\n".join(lines)


def _modes(args: argparse.Namespace) -> int:
    import pinflex

    robot = pinflex.load(args.robot, closures=args.closures, flex=args.flex,
                         package_dir=args.package_dir)
    pose = _pose(args)
    stiff = stiffness_pairs(args.stiffness)
    options = pinflex.Options(formulation=args.formulation, beam=args.beam,
                              elements=args.elements, lumped=args.lumped,
                              stiffness=stiff, reduce=reduce_arg(args),  # type: ignore[arg-type]
                              tolerance=args.tolerance)
    res = pinflex.modes(robot, pose=pose, n=args.n, options=options)  # type: ignore[arg-type]
    for i, m in enumerate(res.mechanisms):
        print(f"pinflex: zero-stiffness motion {i + 1}: {m.describe()}", file=sys.stderr)
    if args.json:
        print(json.dumps(res.to_dict()))
    else:
        print(_table(res))
    return 0


def _stiffness(args: argparse.Namespace) -> int:
    import numpy as np

    import pinflex

    robot = pinflex.load(args.robot, closures=args.closures, flex=args.flex,
                         package_dir=args.package_dir)
    stiff = stiffness_pairs(args.stiffness)
    options = pinflex.Options(formulation=args.formulation, beam=args.beam,
                              elements=args.elements, stiffness=stiff)  # type: ignore[arg-type]
    st = pinflex.stiffness(robot, args.frame, pose=_pose(args),  # type: ignore[arg-type]
                           options=options)
    defl = None
    if args.wrench:
        try:
            w = [float(v) for v in args.wrench.split(",")]
        except ValueError:
            w = []
        if len(w) != 6 or not all(np.isfinite(w)):
            raise PinflexError(f"--wrench {args.wrench!r}: give six finite numbers "
                               f"fx,fy,fz,mx,my,mz [N, N m]")
        defl = st.deflection(np.array(w))
    if args.json:
        out = st.to_dict()
        if defl is not None:
            out["wrench"] = w
            out["deflection"] = [float(v) for v in defl]
        print(json.dumps(out))
        return 0
    np.set_printoptions(precision=4, suppress=False, linewidth=120)
    print(f"{robot.name}  frame {st.frame}  pose {st.pose}  (frame axes; [x y z rx ry rz])")
    print("stiffness [N/m, N/rad; N m/m, N m/rad]:")
    print(st.stiffness)
    kt, _ = st.principal_translational
    print("principal translational stiffness [N/m]:", np.array2string(kt, precision=4))
    if st.free_directions.shape[1]:
        print(f"{st.free_directions.shape[1]} zero-stiffness direction(s) of the frame")
    if defl is not None:
        print("deflection [m, rad]:", np.array2string(defl, precision=4))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pinflex`` console script."""
    args = _parser().parse_args(argv)
    setup_logging(bool(getattr(args, "verbose", False)))  # "pinflex: warning: ..." lines
    try:
        if args.command == "robots":
            from pinflex.robot.bundled import bundled_robots

            for name in bundled_robots():
                print(name)
            return 0
        if args.command == "stiffness":
            return _stiffness(args)
        if args.command == "superelement":
            import pinflex
            from pinflex.robot.superelement import write_link_superelement

            robot = pinflex.load(args.robot, closures=args.closures, flex=args.flex,
                                 package_dir=args.package_dir)
            spec = write_link_superelement(robot, args.link, args.out, args.method,
                                           args.modes, args.elements)
            print(f"wrote {args.out}; in flex.toml: [links.{args.link}] beam = "
                  f'"superelement", superelement = {json.dumps(spec)}')
            return 0
        if args.command == "modes":
            return _modes(args)
        fn = getattr(args, "func", None) or getattr(args, "run", None)
        if fn is None:
            raise PinflexError(f"unknown command {args.command!r}")
        return int(fn(args))
    except PinflexError as exc:
        print(f"pinflex: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `pinflex modes ... --json | head`
        sys.stderr.close()
        return 0


def command() -> int:
    """The ``pinflex`` console script (and ``python -m pinflex``): :func:`main` on ``sys.argv``.

    The process is the command's own, so the objects its imports made live as long as it
    does: they are frozen out of the garbage collector's scans (``gc.freeze``), which
    spares the full collection that would scan them (``import pinflex`` leaves them with
    the oldest objects: pinflex/__init__.py). :func:`main`, called in a process of the
    caller's, does not.
    """
    gc.freeze()
    return main()


if __name__ == "__main__":
    sys.exit(command())
