"""The benchmark scripts run, and what they print of accuracy holds (never their timings).

Each script runs on its smallest settings in a subprocess, as a user runs it. Timings are
not asserted (the machine is shared; speed targets are the benchmarks' own business), but
the accuracy each one prints is: the default maps within issue 11's 0.05 % of the full
mesh, the default analysis within the bound it states.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> str:
    proc = subprocess.run([sys.executable, *args], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_bench_speed_runs_and_its_accuracy_holds() -> None:
    out = _run("benchmarks/bench_speed.py", "--repeat", "1", "--map-side", "2")
    for name in ("stewart", "fivebar"):
        assert f"\n{name}:" in out
    assert re.search(r"host: pure-Python loop \d+ ns per iteration, LAPACK eigvalsh of 150 "
                     r"rows [0-9.]+ ms", out)  # what machine the ratios are of
    # pinflex default vs converged, and its stated bound vs its own full mesh
    acc = re.findall(r"pinflex default ([0-9.e+-]+) \(stated bound vs its full mesh ([0-9.e+-]+)",
                     out)
    assert len(acc) == 2
    for err, bound in acc:
        assert float(err) < 1e-3  # issue 11: within 0.1 % of the converged reference
        assert float(bound) <= 1e-4  # the default tolerance
    devs = re.findall(r"max deviation from the full mesh ([0-9.e+-]+)", out)
    assert len(devs) == 2 and all(float(d) <= 5e-4 for d in devs)
    # both one-offs are printed: in this process, and as a shell command in a new one
    assert out.count("one-off in this process") == 2
    assert len(re.findall(r"one-off in a new process .*: pinflex modes --json first on this "
                          r"robot [0-9.]+ s, run again \(URDF facts cached\) [0-9.]+ s; "
                          r"OpenSees script, same mesh [0-9.]+ s .*; at equal accuracy "
                          r"[0-9.]+ s", out)) == 2
    # the ratios are at equal accuracy: OpenSees on a mesh at least as accurate as pinflex
    eq = re.findall(r"OpenSees needs (\d+) elements per link to be as accurate as pinflex's "
                    r"default \(error ([0-9.e+-]+) <= ([0-9.e+-]+)\)", out)
    assert len(eq) == 2
    for (_, os_err, pf_err), (err, _) in zip(eq, acc, strict=True):
        assert float(os_err) <= float(err) and pf_err == err
    # repeated, repeated given together, one-off, map; each robot
    assert out.count("OpenSees at equal accuracy") == 8
    assert len(re.findall(r"repeated poses given together \(Analyzer.modes_many, the same 15 "
                          r"poses and answers; not the issue's measure\): pinflex +[0-9.]+ "
                          r"ms/pose; OpenSees at equal accuracy +[0-9.]+ ms/pose -> +[0-9.]+x",
                          out)) == 2
    # a map's way (poses assembled together) against one by one, on the same poses, and
    # where its time goes
    assert len(re.findall(r"map stages per pose \[ms\], 32 poses at a time, 6 modes: loop "
                          r"closure \(together\) [0-9.]+, .*; total [0-9.]+", out)) == 2
    assert len(re.findall(r"analysed 32 at a time \(Analyzer.modes_many: assembled together\) "
                          r"[0-9.]+ ms a pose, one by one \(Analyzer.modes\) [0-9.]+ ms", out)) == 2
    # the repeated poses' two ratios, each from its own rounds (pinflex's best beside
    # OpenSees' same mesh is printed with it, not used for the ratio at equal accuracy)
    assert len(re.findall(r"OpenSees on the same mesh [0-9.]+ ms/pose -> [0-9.e+]+x \(pinflex "
                          r"[0-9.]+ ms/pose in those rounds\)", out)) == 2
    # each round's ratio beside the best times' (repeated poses and one-off, each robot),
    # the pipeline's order against stage by stage, and the host read again at the end
    assert len(re.findall(r"per round \(in turn\): median [0-9.e+]+x, [0-9.e+]+-[0-9.e+]+x",
                          out)) == 4
    assert len(re.findall(r"stages pose by pose [0-9.]+ ms a pose, stage by stage [0-9.]+ ms",
                          out)) == 2
    assert re.search(r"host at the end: pure-Python loop \d+ ns per iteration", out)


def test_bench_maps_runs_and_default_maps_are_within_the_target() -> None:
    out = _run("benchmarks/bench_maps.py", "--side", "3")
    default = [line for line in out.splitlines() if line.strip().startswith("default")]
    assert len(default) == 4
    assert all("(within 5e-04)" in line for line in default), out


def test_study_residual_modes_runs_and_residual_vectors_help() -> None:
    # benchmarks/study_residual_modes.py: at every k, adding all 12 residual vectors per link
    # brings the frequencies closer to the full mesh than the modes alone (4e-6 to 3e-4 for
    # the modes alone, 4e-12 to 1e-9 with them, on the development machine)
    out = _run("benchmarks/study_residual_modes.py")
    rows = re.findall(r"k=\s*\d+: CB ([0-9.e+-]+) .*\+X12 ([0-9.e+-]+)", out)
    assert len(rows) == 6, out
    assert all(float(x) < float(cb) for cb, x in rows)
    # and the residual-vector error bound it checks holds for every mode of both robots
    assert len(re.findall(r"bound [0-9.e+-]+ >= deviation [0-9.e+-]+: every mode", out)) == 2


@pytest.mark.parametrize("args", [("benchmarks/bench_stewart.py", "--repeat", "1"),
                                  ("benchmarks/validation_table.py",)],
                         ids=lambda a: Path(a[0]).name)
def test_benchmark_runs(args: tuple[str, ...]) -> None:
    assert _run(*args).strip()
