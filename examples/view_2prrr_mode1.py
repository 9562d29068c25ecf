"""Mode 1 of the planar 2-PRRR: an offline HTML animation and a PNG still.

Run:  python examples/view_2prrr_mode1.py [OUTPUT_DIR]
Open the HTML file in any browser (it needs no network and no server); the flexible legs
are drawn bent along the beam shape functions, the undeformed robot as a faint ghost.
For a live viewer instead: ``pinflex view robots/2prrr --mode 1``.
"""

import sys
from pathlib import Path

import pinflex
import pinflex.viz as viz

HERE = Path(__file__).resolve().parent


def main(out_dir: Path) -> None:
    robot = pinflex.load(HERE.parent / "robots" / "2prrr")
    result = pinflex.modes(robot, n=4)
    frames = viz.mode_frames(result, 1, robot=robot)
    out_dir.mkdir(parents=True, exist_ok=True)
    page = viz.write_html(result, 1, out_dir / "mode1_2prrr.html", frames=frames)
    still = viz.write_png(result, 1, out_dir / "mode1_2prrr_still.png", frames=frames)
    print(f"{frames.title}; amplitude x{frames.amplitude:.3g}, "
          f"largest drawn displacement {1000 * frames.max_displacement:.0f} mm")
    print(f"wrote {page} and {still}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("."))
