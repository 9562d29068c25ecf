"""Every mode of a robot on one offline page, and a PNG grid of the first modes.

Run:  python examples/view_modes.py [ROBOT] [--flex F] [--closures F] [-n N] [--out DIR]
                                    [--camera VIEW] [--color urdf|displacement]

ROBOT is a bundled robot name (default 2prrr), a robot directory or a URDF file; for
example the Gepetto Delta of shared/third_party with pinflex's data for it:

    python examples/view_modes.py ../shared/third_party/example-parallel-robots/robots/robot_delta \
        --flex examples/gepetto_delta/flex.toml

Writes OUT/<robot>_modes.html (open it in any browser, no network needed; a click on a
mode plays it; <robot>_modes.html#mode=3 opens mode 3) and OUT/<robot>_modes.png (a grid
of the first six modes). The same as ``pinflex view ROBOT --html F`` and
``pinflex view ROBOT --png F -n 6``.
"""

import argparse
from pathlib import Path

import pinflex
import pinflex.viz as viz


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("robot", nargs="?", default="2prrr")
    p.add_argument("--flex", default=None)
    p.add_argument("--closures", default=None)
    p.add_argument("-n", type=int, default=6, help="number of modes (default 6)")
    p.add_argument("--out", type=Path, default=Path("."))
    p.add_argument("--camera", default=None)
    p.add_argument("--color", default="urdf", choices=["urdf", "displacement"])
    args = p.parse_args()
    robot = pinflex.load(args.robot, closures=args.closures, flex=args.flex)
    result = pinflex.modes(robot, n=args.n)
    ks = list(range(1, result.frequencies_hz.size + 1))
    frames = {k: viz.mode_frames(result, k, robot=robot) for k in ks}
    args.out.mkdir(parents=True, exist_ok=True)
    page = viz.write_modes_html(result, args.out / f"{robot.name}_modes.html", ks,
                                frames=frames, camera=args.camera, colour=args.color)
    grid = viz.write_png(result, ks[:6], args.out / f"{robot.name}_modes.png", frames=frames,
                         camera=args.camera, colour=args.color)
    for k in ks:
        f = frames[k]
        print(f"{f.title}: amplitude x{f.amplitude:.3g}, "
              f"largest drawn displacement {1000 * f.max_displacement:.3g} mm")
    print(f"wrote {page} and {grid}")


if __name__ == "__main__":
    main()
