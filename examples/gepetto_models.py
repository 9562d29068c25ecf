"""The Gepetto 5-bar and Delta analysed with sections cut from their own STL meshes.

The models (example-parallel-robots, BSD-3) are read as they are from
``shared/third_party/example-parallel-robots/robots`` (or the directory given as the
first argument): their URDF, robot.yaml and meshes are not modified. Only the flex.toml
comes from here (``examples/gepetto_5bar``, ``examples/gepetto_delta``), given with
``flex=``; the meshes (``package:///rod1.stl``) resolve inside the model's own directory,
its package directory. Every flexible link says ``section = "auto"``: its mesh is cut
perpendicular to the beam axis and each cut solved by sectionproperties
(``pip install "pinflex[mesh]"``).

For the Delta, the first mode is compared with hand-written rectangle sections of the
bars' 10 x 2.5 mm cut, in both orientations: swapping width and height is the mistake a
user measuring STL extents by hand can make without noticing.

Run: ``python examples/gepetto_models.py [THIRD_PARTY_DIR]``.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import pinflex

HERE = Path(__file__).resolve().parent
THIRD_PARTY = HERE.parents[1] / "shared" / "third_party" / "example-parallel-robots" / "robots"
MODELS = {"gepetto_5bar": "5bar_linkage", "gepetto_delta": "robot_delta"}
DELTA_BARS = ("rod1", "rod2", "connecting_rod1", "connecting_rod2")


def analyse(example: str, third_party: Path = THIRD_PARTY, n: int = 6) -> pinflex.ModalResult:
    """Modes of one Gepetto model with its example flex.toml.

    Args:
        example: "gepetto_5bar" or "gepetto_delta".
        third_party: the directory holding the Gepetto models.
        n: number of modes.
    """
    robot = pinflex.load(third_party / MODELS[example], flex=HERE / example / "flex.toml")
    return pinflex.modes(robot, n=n)


def delta_rectangles(width: float, height: float, third_party: Path = THIRD_PARTY,
                     n: int = 6) -> pinflex.ModalResult:
    """The Delta with hand-written rectangle sections on its four bars.

    Args:
        width: rectangle width along the beam's local y [m].
        height: rectangle height along local z [m].
        third_party: the directory holding the Gepetto models.
        n: number of modes.
    """
    import tomllib

    flex = tomllib.loads((HERE / "gepetto_delta" / "flex.toml").read_text())
    for ln in DELTA_BARS:
        flex["links"][ln]["section"] = {"shape": "rectangle", "width": width, "height": height}
    robot = pinflex.load(third_party / MODELS["gepetto_delta"], flex=flex)
    return pinflex.modes(robot, n=n)


def main(argv: list[str]) -> int:
    logging.basicConfig(level=logging.WARNING, format="pinflex: warning: %(message)s")
    tp = Path(argv[0]) if argv else THIRD_PARTY
    if not tp.is_dir():
        print(f"the Gepetto models are not at {tp}: give their directory", file=sys.stderr)
        return 2
    for ex in MODELS:
        res = analyse(ex, tp)
        print(f"{ex} ({MODELS[ex]}): {len(res.mechanisms)} mechanism mode(s); "
              f"frequencies [Hz]: {', '.join(f'{f:.4g}' for f in res.frequencies_hz)}")
        for b in res.assembly.structure.beams:
            s = b.section
            print(f"  {b.name}: L = {b.length:.4g} m, A = {s.A:.4g} m^2, Iy = {s.Iy:.4g}, "
                  f"Iz = {s.Iz:.4g}, J = {s.J:.4g} m^4"
                  + (f" ({len(b.sections)} sections)" if b.sections else "")
                  + f"  [{s.source}]")
    auto = analyse("gepetto_delta", tp).frequencies_hz[0]
    right = delta_rectangles(0.010, 0.0025, tp).frequencies_hz[0]
    swapped = delta_rectangles(0.0025, 0.010, tp).frequencies_hz[0]
    print(f"Delta mode 1: mesh sections {auto:.4g} Hz; rectangle 10 (y) x 2.5 (z) mm "
          f"{right:.4g} Hz; swapped 2.5 (y) x 10 (z) mm {swapped:.4g} Hz")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
