"""Count the bad inputs that pinflex answers as its error contract says (issue 9).

Each case runs the real command line (``python -m pinflex`` in a subprocess, so the C++
parser's own output would count) on a copy of a bundled robot with one thing broken. A case
passes when the exit status is 2 and stderr is ONE line starting ``pinflex: error:`` (no
traceback). Usage: ``PYTHONPATH=$PWD python benchmarks/bad_inputs.py`` (about 40 s).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "robots"
sys.path.insert(0, str(ROOT / "tests"))

from chain_robot import write_chain  # noqa: E402


def pkg(tmp: Path, name: str = "2prrr") -> Path:
    d = tmp / f"{name}-{len(list(tmp.iterdir()))}"
    shutil.copytree(ROBOTS / name, d)
    return d


def sub(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, (old, path)
    path.write_text(text.replace(old, new, 1))


def cases(tmp: Path) -> list[tuple[str, Callable[[], list[str]]]]:
    def flex_edit(old: str, new: str, robot: str = "2prrr") -> Callable[[], list[str]]:
        def make() -> list[str]:
            d = pkg(tmp, robot)
            sub(d / "flex.toml", old, new)
            return ["modes", str(d)]
        return make

    def file_bytes(name: str, data: bytes) -> Callable[[], list[str]]:
        def make() -> list[str]:
            d = pkg(tmp)
            (d / name).write_bytes(data)
            return ["modes", str(d)]
        return make

    def as_dir(name: str) -> Callable[[], list[str]]:
        def make() -> list[str]:
            d = pkg(tmp)
            (d / name).unlink()
            (d / name).mkdir()
            return ["modes", str(d)]
        return make

    def superelement(data: bytes, name: str = "link.npz") -> Callable[[], list[str]]:
        def make() -> list[str]:
            d = pkg(tmp, "fivebar")
            np.savez(d / "good.npz", K=np.eye(12), M=np.eye(12))
            raw = (d / "good.npz").read_bytes()
            (d / name).write_bytes(data if data else raw[: len(raw) // 2])
            spec = (f'{{ K = "{name}", M = "{name}" }}' if name.endswith(".mtx")
                    else f'"{name}"')
            sub(d / "flex.toml", "[links.proximal_1]",
                f'[links.proximal_1]\nbeam = "superelement"\nsuperelement = {spec}')
            return ["modes", str(d)]
        return make

    def self_closure() -> list[str]:
        d = pkg(tmp)
        sub(d / "robot.yaml", "closed_loop: [['dummy_2', 'platform_B2']]",
            "closed_loop: [['dummy_2', 'dummy_2']]")
        return ["modes", str(d)]

    def cli(*args: str) -> Callable[[], list[str]]:
        return lambda: list(args)

    return [
        ("binary flex.toml", file_bytes("flex.toml", b"\x89PNG\r\n\x1a\n\x00\xff")),
        ("binary robot.yaml", file_bytes("robot.yaml", b"\xff\xfe\x00garbage")),
        ("latin-1 flex.toml", file_bytes("flex.toml", "# \xe9\n".encode("latin-1"))),
        ("deeply nested TOML", file_bytes("flex.toml", b"x = " + b"[" * 50000 + b"]" * 50000)),
        ("deeply nested YAML", file_bytes("robot.yaml", b"a: " + b"[" * 50000 + b"]" * 50000)),
        ("flex.toml is a directory", as_dir("flex.toml")),
        ("robot.yaml is a directory", as_dir("robot.yaml")),
        ("robot.urdf is a directory", as_dir("robot.urdf")),
        ("damaged .npz super-element", superelement(b"")),
        ("garbage .npz super-element", superelement(b"PK\x03\x04 not a zip")),
        ("huge .mtx header", superelement(
            b"%%MatrixMarket matrix coordinate real general\n1000000 1000000 1\n1 1 1\n",
            "k.mtx")),
        ("NaN tube inner radius", flex_edit("inner_radius = 0.041", "inner_radius = nan",
                                            "ur5flex")),
        ("E = 1e-308", flex_edit("E = 210e9", "E = 1e-308")),
        ("E = 1e308", flex_edit("E = 210e9", "E = 1e308")),
        ("rho = 1e-308", flex_edit("rho = 4222.71", "rho = 1e-308")),
        ("NaN pose value in flex.toml", flex_edit("mot1 = 0.0", "mot1 = nan")),
        ("inf pose value in flex.toml", flex_edit("mot1 = 0.0", "mot1 = inf")),
        ("1e308 pose value in flex.toml", flex_edit("mot1 = 0.0", "mot1 = 1e308")),
        ("elements = 100000 in flex.toml", flex_edit("elements = 4", "elements = 100000")),
        ("--elements 100000", cli("modes", "2prrr", "--elements", "100000")),
        ("2000-link chain", lambda: ["modes", str(write_chain(tmp / "chain", 2000))]),
        ("stiffness 1e308", cli("modes", "2prrr", "--stiffness", "mot1=1e308")),
        ("--pose mot1=nan", cli("modes", "2prrr", "--pose", "mot1=nan")),
        ("NaN wrench", cli("stiffness", "fivebar", "--frame", "tool", "--wrench",
                           "1,nan,0,0,0,0")),
        ("--elements 0", cli("modes", "2prrr", "--elements", "0")),
        ("--elements -3", cli("modes", "2prrr", "--elements", "-3")),
        ("--reduce -1", cli("modes", "2prrr", "--reduce", "-1")),
        ("-n x", cli("modes", "2prrr", "-n", "x")),
        ("-n 0", cli("modes", "2prrr", "-n", "0")),
        ("--beam foo", cli("modes", "2prrr", "--beam", "foo")),
        ("--formulation foo", cli("modes", "2prrr", "--formulation", "foo")),
        ("unknown option", cli("modes", "2prrr", "--nope")),
        ("missing robot argument", cli("modes")),
        ("--stiffness mot1=-1", cli("modes", "2prrr", "--stiffness", "mot1=-1")),
        ("--stiffness mot1=abc", cli("modes", "2prrr", "--stiffness", "mot1=abc")),
        ("stiffness of the ground frame", cli("stiffness", "2prrr", "--frame", "ground")),
        ("stiffness of a locked slider", cli("stiffness", "2prrr", "--frame", "slider_1")),
        ("superelement --elements 0", cli("superelement", "2prrr", "--link", "proximal_1",
                                          "--elements", "0", "--out", str(tmp / "z.npz"))),
        ("superelement --modes -1", cli("superelement", "2prrr", "--link", "proximal_1",
                                        "--modes", "-1", "--out", str(tmp / "z.npz"))),
        ("closure of a frame with itself", self_closure),
        ("check of a missing directory", cli("check", str(tmp / "nope"))),
        ("map -n 0", cli("map", "2prrr", "--grid", "mot1=0:0.1:2", "-n", "0")),
    ]


def main() -> int:
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        ok = 0
        all_cases = cases(tmp)
        for name, make in all_cases:
            args = make()
            p = subprocess.run([sys.executable, "-m", "pinflex", *args], capture_output=True,
                               text=True, timeout=300)
            lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
            good = (p.returncode == 2 and len(lines) == 1
                    and lines[0].startswith("pinflex: error:"))
            ok += good
            print(f"{'ok  ' if good else 'FAIL'} {name}: exit {p.returncode}; "
                  f"{lines[0][:150] if lines else '(no stderr)'}"
                  f"{'' if len(lines) <= 1 else f' (+{len(lines) - 1} lines)'}")
        if (tmp / "z.npz").exists():
            print("FAIL superelement wrote a file")
            ok -= 1
        print(f"{ok}/{len(all_cases)} bad inputs answered with exit 2 and one line")
        return 0 if ok == len(all_cases) else 1


if __name__ == "__main__":
    sys.exit(main())
