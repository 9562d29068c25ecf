"""Random mutation of bundled packages' three files (issue 9): every trial ends in exit 2
with one line on stderr, or in a valid result (exit 0, finite frequencies); never a
traceback, never a NaN.

Mutations (seeded, bounded count): delete or duplicate a line, a number to 0, -1, nan, inf,
1e308 or 'x', two names swapped, the file truncated. The command line runs in-process
(``pinflex.cli.main.main``), so an exception that escapes it fails the test with its
traceback.
"""

from __future__ import annotations

import json
import math
import random
import re
import shutil
from pathlib import Path

import pytest

from pinflex.cli.main import main

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
FILES = ("robot.urdf", "robot.yaml", "flex.toml")
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w.])")
NAME = re.compile(r"\b[a-z][a-z0-9]*_[a-z0-9_]+\b")
TRIALS = 100  # per robot and test


def mutate(text: str, rng: random.Random) -> str:
    lines = text.splitlines(keepends=True)
    kind = rng.choice(["delete", "duplicate", "number", "number", "number", "swap", "truncate"])
    if kind == "delete" and lines:
        del lines[rng.randrange(len(lines))]
        return "".join(lines)
    if kind == "duplicate" and lines:
        i = rng.randrange(len(lines))
        lines.insert(i, lines[i])
        return "".join(lines)
    if kind == "number":
        spots = list(NUMBER.finditer(text))
        if spots:
            m = rng.choice(spots)
            new = rng.choice(["0", "-1", "nan", "inf", "1e308", "x"])
            return text[: m.start()] + new + text[m.end():]
    if kind == "swap":
        names = sorted(set(NAME.findall(text)))
        if len(names) >= 2:
            a, b = rng.sample(names, 2)
            return re.sub(rf"\b({re.escape(a)}|{re.escape(b)})\b",
                          lambda m: b if m.group(1) == a else a, text)
    return text[: rng.randrange(len(text) + 1)]  # truncate


def trial(src: Path, dst: Path, rng: random.Random, files: tuple[str, ...]) -> str:
    shutil.copytree(src, dst)
    changed = []
    for _ in range(rng.choice([1, 1, 2])):
        name = rng.choice([f for f in files if (dst / f).exists()])
        (dst / name).write_text(mutate((dst / name).read_text(), rng))
        changed.append(name)
    return ", ".join(changed)


def run_trials(robot: str, files: tuple[str, ...], tmp_path: Path, capsys) -> dict[str, int]:
    rng = random.Random(f"pinflex-issue9-{robot}-{len(files)}")  # seeded: same trials each run
    outcomes = {"error": 0, "result": 0}
    for k in range(TRIALS):
        d = tmp_path / f"t{k}"
        what = trial(ROBOTS / robot, d, rng, files)
        try:
            rc = main(["modes", str(d), "-n", "3", "--json"])
        except SystemExit as exc:
            rc = int(exc.code or 0)
        out, err = capsys.readouterr()
        assert "Traceback" not in err, (k, what, err)
        if rc == 2:
            lines = [ln for ln in err.splitlines() if ln.strip()]
            assert len(lines) == 1 and lines[0].startswith("pinflex: error:"), (k, what, err)
            outcomes["error"] += 1
        else:
            assert rc == 0, (k, what, rc, err)
            res = json.loads(out)
            assert all(math.isfinite(f) and f > 0 for f in res["frequencies_hz"]), (k, what, out)
            outcomes["result"] += 1
    assert sum(outcomes.values()) == TRIALS
    return outcomes


@pytest.mark.parametrize("robot", ["fivebar", "2prrr", "3t1r", "stewart", "ur5flex"])
def test_random_mutations_of_side_files(robot: str, tmp_path: Path, capsys) -> None:
    """robot.yaml and flex.toml (this branch's readers)."""
    run_trials(robot, ("robot.yaml", "flex.toml"), tmp_path, capsys)


@pytest.mark.parametrize("robot", ["fivebar", "2prrr", "3t1r", "stewart", "ur5flex"])
def test_random_mutations_of_all_three_files(robot: str, tmp_path: Path, capsys) -> None:
    """robot.urdf too (its reader is the urdf branch's, merged)."""
    run_trials(robot, FILES, tmp_path, capsys)
