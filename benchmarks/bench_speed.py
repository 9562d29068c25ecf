#!/usr/bin/env python3
"""pinflex with default options against OpenSeesPy, on the model as a user writes it.

The 6-UPS Stewart platform and the five-bar written as a user meshes them (flex.toml
``elements = 10`` per leg tube, resp. 20 per link, in a temporary copy of the bundled
package), first 10 modes, default options (automatic reduction). OpenSeesPy runs its
independent models of the same robots (tests/opensees_models.py, elasticBeamColumn with
consistent mass, ARPACK on its fastest correct system, ProfileSPD) in this process, on the
same mesh and at equal accuracy (below). Accuracy of each side is against a converged
reference: pinflex's exact continuous members (Wittrick-Williams), which agree with
64-element meshes to < 1e-6 (tests/test_link_kinds.py).

What each side caches: pinflex's Robot keeps, between poses, each link's matrices in its
own axes, their Craig-Bampton family (one per distinct link: equal links share it) and
the number of link modes of the first trial (sized by one solve at the reference pose);
all built lazily on the first analysis and counted in the one-off time. Nothing else is
kept between poses (a pose's answer is that of a fresh analysis), and the loop closure
is solved at every pose. OpenSees keeps nothing: its model is built and solved at each
call (its geometry changes with the pose; the home pose is timed, the others cost the
same). The stage breakdown calls the pipeline's public stages one by one.

Equal accuracy. On the same mesh the two sides are not equally accurate: pinflex's default
adds its reduction's error (bounded by ``tolerance``) to the mesh's, so OpenSees on the
user's mesh is the more accurate answer. Two comparisons at equal accuracy are printed
beside the same-mesh one, and the targets are judged on the first (issue 11 asks for the
ratios "at equal accuracy"): OpenSees on its coarsest mesh that is at least as accurate as
pinflex's default answer (fewest elements per link, each link meshed alike, searched from
1 up to the user's count), and pinflex on the full mesh as given (``reduce=False``), as
accurate as OpenSees on it.

Two one-offs are told apart: in this process (``pinflex.load`` + ``pinflex.modes`` against
building and solving the OpenSees model, both with their modules imported: a notebook or
a script that analyses once), and in a new process each (``pinflex modes`` as a shell
command against a new ``python`` running the OpenSees model: interpreter start and
imports included, what a CLI user waits for), the latter both as the first command on a
robot and as a command run again (pinflex then reads the URDF facts it cached on disk).

Maps are timed as a user runs them (``pinflex.map``, one process: its poses analysed 32 at
a time, their assemblies made together by ``Analyzer.modes_many``), beside the same poses
analysed one by one (``Analyzer.modes``, the same Analyzer and caches) and the map's stages
(the loop closure and the structure per pose, the assembly and the bounds per chunk).

Timings are best of ``--repeat`` runs (the machine is shared: noisy).

    PYTHONPATH=$PWD python benchmarks/bench_speed.py [--repeat 5] [--map-side 12]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import opensees_models as om  # noqa: E402

import pinflex  # noqa: E402
from pinflex._blas import one_blas_thread  # noqa: E402
from pinflex.analysis import eigens, reduction_sizing, solve_structure  # noqa: E402
from pinflex.core.assembly import assemble  # noqa: E402
from pinflex.core.assembly.batch import assemble_many  # noqa: E402
from pinflex.core.autoreduce import (  # noqa: E402
    error_estimates,
    error_estimates_many,
    sized_trial,
)
from pinflex.core.solvers.modal import solve as modal_solve  # noqa: E402
from pinflex.robot.pose import Pose, solve_pose, solve_poses  # noqa: E402
from pinflex.robot.structure import structure_at  # noqa: E402

N = 10


def best(fn: Callable[[], object], repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def paired(fa: Callable[[], object], fb: Callable[[], object], repeat: int
           ) -> tuple[float, float]:
    """Best times of ``fa`` and ``fb`` run in turn (a load that comes and goes on the
    shared machine then weighs on both sides alike)."""
    ta, tb = rounds_in_turn(fa, fb, repeat)
    return min(ta), min(tb)


def rounds_in_turn(fa: Callable[[], object], fb: Callable[[], object], repeat: int
                   ) -> tuple[list[float], list[float]]:
    """The times of ``fa`` and ``fb`` in each of ``repeat`` rounds, run in turn."""
    ta, tb = [], []
    for _ in range(repeat):
        for f, ts in ((fa, ta), (fb, tb)):
            t = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t)
    return ta, tb


def per_round(ta: list[float], tb: list[float], per_a: int = 1) -> str:
    """The ratio ``tb / (ta / per_a)`` of each round: its median and range.

    Beside the ratio of the best times (what the targets are judged on): the host's slow
    spells last seconds and come and go within a run (a 6-UPS pose took 3.0 ms, then 5.5
    ms, minutes apart, at one pure-Python loop speed, 20-24 ns), and a round's two sides
    run within a third of a second of each other.
    """
    r = np.array(tb) / (np.array(ta) / per_a)
    return f"per round (in turn): median {np.median(r):.3g}x, {r.min():.3g}-{r.max():.3g}x"


def run_process(argv: list[str], env: dict[str, str] | None = None) -> None:
    """Run a command to its end (its output discarded); a failure stops the benchmark."""
    proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                          env=env)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode}): {proc.stderr[-500:]}")


def new_process(pkg: Path, opensees_call: str, repeat: int, equal_call: str) -> str:
    """The one-off as a shell command: a new Python process each, imports included.

    pinflex: ``python -m pinflex modes PKG -n 10 --json`` (the ``pinflex`` command), twice:
    as the first command on this robot (an empty URDF cache, new for each run: the URDF is
    read with yourdfpy, which imports trimesh) and as a command run again (the URDF facts
    from the cache the first run wrote: :mod:`pinflex.io.urdf_cache`). OpenSees: a new
    ``python -c`` that imports tests/opensees_models.py and builds and solves the same mesh
    (it keeps nothing between runs), on the user's mesh (``opensees_call``) and on its
    mesh at pinflex's accuracy (``equal_call``). Run in turn, best of ``repeat``. Also
    timed: a process that only imports numpy, scipy.linalg and pinocchio (what pinflex
    cannot start without), and the same with yourdfpy.
    """
    py = sys.executable
    tests = str(ROOT / "tests")
    cmd = [py, "-m", "pinflex", "modes", str(pkg), "-n", str(N), "--json"]
    def script(call: str) -> list[str]:
        return [py, "-c", f"import sys; sys.path.insert(0, {tests!r}); "
                          f"import opensees_models as om; om.{call}"]

    with tempfile.TemporaryDirectory() as tmp:
        def cold() -> None:
            shutil.rmtree(Path(tmp) / "cold", ignore_errors=True)
            run_process(cmd, {**os.environ, "PINFLEX_CACHE_DIR": str(Path(tmp) / "cold")})

        warm_env = {**os.environ, "PINFLEX_CACHE_DIR": str(Path(tmp) / "warm")}
        run_process(cmd, warm_env)  # writes the facts the runs timed read
        t_pf, t_os = paired(cold, lambda: run_process(script(opensees_call)), repeat)
        t_again, t_eq = paired(lambda: run_process(cmd, warm_env),
                               lambda: run_process(script(equal_call)), repeat)
    base = "import numpy, scipy.linalg, pinocchio"
    t_base, t_urdf = paired(lambda: run_process([py, "-c", base]),
                            lambda: run_process([py, "-c", base + ", yourdfpy"]), repeat)
    return (f"  one-off in a new process (a shell command, interpreter and imports included): "
            f"pinflex modes --json first on this robot {t_pf:.2f} s, run again (URDF facts "
            f"cached) {t_again:.2f} s; OpenSees script, same mesh {t_os:.2f} s -> "
            f"{t_os / t_pf:.2g}x, {t_os / t_again:.2g}x; at equal accuracy {t_eq:.2f} s -> "
            f"{t_eq / t_pf:.2g}x, {t_eq / t_again:.2g}x; a process importing numpy, "
            f"scipy.linalg and pinocchio {t_base:.2f} s, with yourdfpy {t_urdf:.2f} s")


def user_copy(name: str, elements: int, where: Path) -> Path:
    """The bundled package with ``elements`` per link written in its flex.toml."""
    dest = where / f"{name}_{elements}"
    shutil.copytree(ROOT / "robots" / name, dest)
    toml = dest / "flex.toml"
    text = toml.read_text()
    text, k = re.subn(r"(?m)^elements\s*=\s*\d+", f"elements = {elements}", text)
    if k == 0:
        text = text.replace("[defaults]\n", f"[defaults]\nelements = {elements}\n", 1)
    toml.write_text(text)
    return dest


def coarsest_mesh(opensees: Callable[[int], np.ndarray], ref: np.ndarray, goal: float,
                  most: int) -> tuple[int, float]:
    """OpenSees' fewest elements per link (1 to ``most``) whose largest relative frequency
    error against ``ref`` is at most ``goal``, and that error (``most`` if none is)."""
    err = float("inf")
    for el in range(1, most + 1):
        err = float(np.max(np.abs(opensees(el) / ref - 1)))
        if err <= goal:
            return el, err
    return most, err


def machine() -> str:
    blas = "?"
    try:
        cfg = np.show_config(mode="dicts")  # type: ignore[call-arg]
        b = cfg["Build Dependencies"]["blas"]  # type: ignore[index]
        blas = f"{b.get('name')} {b.get('version', '')}".strip()
    except (TypeError, KeyError):
        pass
    return (f"{platform.machine()} {os.cpu_count()} cores, {platform.python_implementation()} "
            f"{platform.python_version()}, numpy {np.__version__} ({blas}), "
            f"pinflex {pinflex.__version__}")


def host_speed(repeat: int) -> str:
    """What this machine does in a pure-Python loop and in LAPACK, to compare machines.

    The ratios depend on the machine, not only on the code: pinflex's per-pose work is
    interpreted Python around small LAPACK calls, OpenSees' is compiled C++. Seen here:
    on two machines of the same kind and library versions, OpenSees' 6-UPS solve took
    about the same (167-179 ms) while pinflex's stages took 1.6-1.8 times as long on one
    (README, Speed).
    """
    def loop() -> None:
        s = 0
        for i in range(1_000_000):
            s += i

    rng = np.random.default_rng(0)
    A = rng.standard_normal((150, 150))
    A = A @ A.T
    with one_blas_thread():
        t_eig = best(lambda: [np.linalg.eigvalsh(A) for _ in range(20)], repeat) / 20
    return (f"host: pure-Python loop {best(loop, repeat) * 1e3:.0f} ns per iteration, "
            f"LAPACK eigvalsh of 150 rows {t_eig * 1e3:.2f} ms (one thread)")


def poses_stewart(k: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(1)
    return [{f"mot_{i}": float(v) for i, v in enumerate(rng.uniform(-0.02, 0.02, 6), 1)}
            for _ in range(k)]


def poses_fivebar(k: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(1)
    return [{"mot1": float(a), "mot2": float(b)} for a, b in rng.uniform(-0.15, 0.15, (k, 2))]


TARGETS = {("stewart", "repeated"): 50.0, ("stewart", "one-off"): 5.0,
           ("stewart", "map"): 300.0, ("fivebar", "map"): 1000.0}
"""Issue 11's targets: ratios to OpenSeesPy at equal accuracy, map throughputs [poses/s]."""


def target(name: str, what: str, value: float) -> str:
    goal = TARGETS.get((name, what))
    if goal is None:
        return ""
    return f"   [target {goal:g}: {'met' if value >= goal else 'NOT met'}]"


def stages(robot: pinflex.Robot, ps: list[dict[str, float]], repeat: int) -> None:
    """Where a repeated pose's time goes, by calling the pipeline's public stages.

    Each pose's stages are timed one after the other (a load that comes and goes weighs
    on all of them alike); per stage, the best of ``repeat`` sweeps. The assembly and the
    eigensolve are timed again after ``solve_structure`` has done them (on warm caches):
    the rest of ``solve_structure`` is an upper bound.
    """
    opts = pinflex.Options()
    sizing = reduction_sizing(robot, N, opts)  # the Analyzer's first trial (cached)
    names = ("loop closure", "structure at the pose", "solve_structure", "assembly",
             "eigensolve")
    sums = np.zeros((repeat, len(names)))
    dofs = set()
    with one_blas_thread():  # as the analysis runs them
        for r in range(repeat):
            for p in ps:
                t0 = time.perf_counter()
                q = solve_pose(robot, p).q
                t1 = time.perf_counter()
                s = structure_at(robot, q, opts)
                t2 = time.perf_counter()
                a, _, _ = solve_structure(s, N, opts, sizing, robot.cache)
                t3 = time.perf_counter()
                a = assemble(a.structure, plans=robot.cache)  # the structure it solved
                t4 = time.perf_counter()
                modal_solve(a.K, a.M, N, a.mechanisms, check_symmetric=False)  # as solve_structure
                t5 = time.perf_counter()
                sums[r] += np.diff([t0, t1, t2, t3, t4, t5])
                dofs.add(a.n)
    t = dict(zip(names, sums.min(axis=0) / len(ps) * 1e3, strict=True))
    rest = t["solve_structure"] - t["assembly"] - t["eigensolve"]
    print(f"  stages per pose [ms], eigensolve on {sorted(dofs)} DOFs: "
          + ", ".join(f"{k} {v:.2f}" for k, v in t.items())
          + f" (rest of solve_structure: error bounds, truncation, checks {rest:.2f})")


def locality(robot: pinflex.Robot, ps: list[dict[str, float]], repeat: int) -> None:
    """The same work pose by pose and stage by stage, in turn: what the pipeline's order costs.

    One by one, each pose goes through the stages of :func:`stages` (loop closure,
    structure, the links' trial, assembly, eigensolve, error bounds) before the next; stage
    by stage, each stage runs for all the poses before the next stage. The arithmetic is
    the same; stage by stage, each stage's code (the interpreter's, numpy's, LAPACK's,
    Pinocchio's) runs again before other code displaces it from the processor's caches
    and branch predictors, the likely reason it is faster (this machine shows no hardware
    counters to confirm it). Medians of ``repeat`` rounds, the two orders in turn.
    """
    opts = pinflex.Options()
    sizing = reduction_sizing(robot, N, opts)

    def pose_by_pose() -> None:
        for p in ps:
            s = structure_at(robot, solve_pose(robot, p).q, opts)
            a = assemble(sized_trial(s, sizing)[0], plans=robot.cache)
            e = modal_solve(a.K, a.M, N, a.mechanisms, check_symmetric=False)
            error_estimates(a, e.omega2, e.shapes)

    def stage_by_stage() -> None:
        ss = [structure_at(robot, q, opts) for q in [solve_pose(robot, p).q for p in ps]]
        asms = [assemble(sized_trial(s, sizing)[0], plans=robot.cache) for s in ss]
        eigs = [modal_solve(a.K, a.M, N, a.mechanisms, check_symmetric=False) for a in asms]
        for a, e in zip(asms, eigs, strict=True):
            error_estimates(a, e.omega2, e.shapes)

    with one_blas_thread():
        t_pose, t_stage = rounds_in_turn(pose_by_pose, stage_by_stage, repeat)
    a, b = np.median(t_pose) / len(ps) * 1e3, np.median(t_stage) / len(ps) * 1e3
    print(f"  the same {len(ps)} poses' stages pose by pose {a:.2f} ms a pose, stage by stage "
          f"{b:.2f} ms (medians of {repeat} rounds in turn): the order alone costs "
          f"{a / b - 1:.0%}")


def _closed(p: Pose | Exception) -> Pose:
    """A pose of :func:`solve_poses`, or its error raised (the benchmark's poses close)."""
    if isinstance(p, Exception):
        raise p
    return p


def map_stages(robot: pinflex.Robot, poses: list[dict[str, float]], repeat: int,
               n: int = 6, chunk: int = 32) -> None:
    """Where a map pose's time goes: the stages of ``Analyzer.modes_many``, chunk by chunk.

    Per chunk, the loop closure of all its poses at once (their Newton iterations
    together); per pose, the structure (as in :func:`stages`) and its sized first trial
    (the chunk's truncations shared); per chunk, the assembly and the error bounds of all
    its poses at once, and the eigensolves as a map makes them (:func:`eigens`: together up
    to ``BATCH_ROWS_MAX`` rows, else pose by pose). Best of ``repeat`` sweeps per stage.
    """
    opts = pinflex.Options()
    sizing = reduction_sizing(robot, n, opts)
    names = ("loop closure (together)", "structure at the pose", "sized trial",
             "assembly (together)", "eigensolve", "error bounds (together)")
    sums = np.zeros((repeat, len(names)))
    with one_blas_thread():
        for r in range(repeat):
            for c in range(0, len(poses), chunk):
                t0 = time.perf_counter()
                qs = [_closed(p).q for p in solve_poses(robot, poses[c : c + chunk])]
                t1 = time.perf_counter()
                ss = [structure_at(robot, q, opts) for q in qs]
                t2 = time.perf_counter()
                memo: dict[tuple[int, ...], tuple[object, ...]] = {}
                trials = [sized_trial(s, sizing, memo)[0] if sizing else s for s in ss]
                t3 = time.perf_counter()
                asms = assemble_many(trials, "exact", robot.cache)
                t4 = time.perf_counter()
                eigs = eigens(asms, n)
                t5 = time.perf_counter()
                error_estimates_many(asms, np.array([e.omega2 for e in eigs]),
                                     [e.shapes for e in eigs])
                t6 = time.perf_counter()
                sums[r] += np.diff([t0, t1, t2, t3, t4, t5, t6])
    t = dict(zip(names, sums.min(axis=0) / len(poses) * 1e3, strict=True))
    print(f"  map stages per pose [ms], {chunk} poses at a time, {n} modes: "
          + ", ".join(f"{k} {v:.2f}" for k, v in t.items())
          + f"; total {sum(t.values()):.2f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--map-side", type=int, default=12, help="map grid points per axis")
    args = ap.parse_args()
    print("machine:", machine())
    print(host_speed(args.repeat))
    print("(shared with other jobs while measured: best of", args.repeat, "runs)")
    tmp = Path(tempfile.mkdtemp())
    cases = (("stewart", 10, poses_stewart, lambda el: om.stewart_frequencies(N, el, 1e14),
              "stewart_frequencies({n}, {el}, 1e14)"),
             ("fivebar", 20, poses_fivebar, lambda el: om.fivebar_frequencies(N, el),
              "fivebar_frequencies({n}, {el})"))
    for name, el, poses, opensees, call in cases:
        pkg = user_copy(name, el, tmp)
        robot = pinflex.load(pkg)
        ref = pinflex.modes(robot, n=N, beam="continuous").frequencies_hz
        res = pinflex.modes(robot, n=N)
        full = pinflex.modes(robot, n=N, reduce=False)
        # OpenSees' frequencies per mesh, for the accuracy searches (each mesh solved
        # once; the timings below call it afresh)
        solved: dict[int, np.ndarray] = {}

        def frequencies(e: int, f: Callable[[int], np.ndarray] = opensees,
                        memo: dict[int, np.ndarray] = solved) -> np.ndarray:
            if e not in memo:
                memo[e] = f(e)
            return memo[e]

        f_os = frequencies(el)
        err_pf = float(np.max(np.abs(res.frequencies_hz / ref - 1)))
        err_full = float(np.max(np.abs(full.frequencies_hz / ref - 1)))
        err_os = float(np.max(np.abs(f_os / ref - 1)))
        print(f"\n{name}: {el} Euler elements per link as written, {N} modes, home pose")
        print(f"  accuracy vs converged (continuous members): pinflex default {err_pf:.1e} "
              f"(stated bound vs its full mesh {res.error_estimate.max():.1e}; full mesh "
              f"{err_full:.1e}), OpenSees same mesh {err_os:.1e}")
        print(f"  DOFs: pinflex default {res.dofs} (full mesh {full.dofs})")
        el_eq, err_eq = coarsest_mesh(frequencies, ref, err_pf, el)
        found = (f"OpenSees needs {el_eq} elements per link to be as accurate as pinflex's "
                 f"default (error {err_eq:.1e} <= {err_pf:.1e})" if err_eq <= err_pf else
                 f"no OpenSees mesh up to {el} elements per link is as accurate as pinflex's "
                 f"default (error {err_eq:.1e} > {err_pf:.1e}): the ratios below favour it")
        print(f"  equal accuracy: {found}; pinflex's full mesh {err_full:.1e}, OpenSees on the "
              f"same mesh {err_os:.1e}")
        # repeated poses of a loaded robot
        an = pinflex.Analyzer(robot, n=N)
        ps = poses(15)
        an.modes(ps[0])

        def sweep(an: pinflex.Analyzer = an, ps: list[dict[str, float]] = ps) -> None:
            for p in ps:
                an.modes(p)

        # each ratio from the best times of its own rounds, taken in turn: pinflex's best
        # of other rounds (here, those beside OpenSees' same mesh) may come from a faster
        # spell of the host (once 92.5x against 38-52x round by round, 2026-12-25)
        t_same, t_os = paired(sweep, lambda el=el, f=opensees: f(el), args.repeat)
        r_pf, r_eq = rounds_in_turn(sweep, lambda el=el_eq, f=opensees: f(el), args.repeat)
        t_pf, t_eq, t_same = min(r_pf) / len(ps), min(r_eq), t_same / len(ps)
        print(f"  repeated poses: pinflex {t_pf * 1e3:7.2f} ms/pose; OpenSees at equal accuracy "
              f"({el_eq} elements) {t_eq * 1e3:7.2f} ms/pose -> {t_eq / t_pf:5.3g}x"
              + target(name, "repeated", t_eq / t_pf)
              + f"; OpenSees on the same mesh {t_os * 1e3:.2f} ms/pose -> {t_os / t_same:.3g}x "
              f"(pinflex {t_same * 1e3:.2f} ms/pose in those rounds); "
              + per_round(r_pf, r_eq, len(ps)) + " at equal accuracy")
        # the same poses given at once, as a user with a list of poses can give them
        # (Analyzer.modes_many: each pose's answer is the one above, bit for bit)
        t_many, t_eq3 = paired(lambda an=an, ps=ps: an.modes_many(ps),
                               lambda el=el_eq, f=opensees: f(el), args.repeat)
        t_many /= len(ps)
        t_eq = min(t_eq, t_eq3)
        print(f"  repeated poses given together (Analyzer.modes_many, the same {len(ps)} "
              f"poses and answers; not the issue's measure): pinflex {t_many * 1e3:7.2f} "
              f"ms/pose; OpenSees at equal accuracy {t_eq * 1e3:7.2f} ms/pose -> "
              f"{t_eq / t_many:5.3g}x")
        whole = pinflex.Analyzer(robot, n=N, reduce=False)
        whole.modes(ps[0])
        t_full, t_os2 = paired(lambda an=whole, ps=ps: [an.modes(p) for p in ps],
                               lambda el=el, f=opensees: f(el), args.repeat)
        t_full /= len(ps)
        t_os = min(t_os, t_os2)
        print(f"  repeated poses, the full mesh as given (reduce=False, {full.dofs} DOFs, error "
              f"{err_full:.1e}; OpenSees on it {err_os:.1e}): pinflex {t_full * 1e3:7.2f} "
              f"ms/pose -> {t_os / t_full:5.3g}x")
        loose = pinflex.Analyzer(robot, n=N, options=pinflex.Options(tolerance=1e-3))
        lres = loose.modes(ps[0])
        full0 = pinflex.modes(robot, ps[0], n=N, reduce=False).frequencies_hz
        err_lo = float(np.max(np.abs(pinflex.modes(robot, n=N, tolerance=1e-3).frequencies_hz
                                     / ref - 1)))
        el_lo, err_os_lo = coarsest_mesh(frequencies, ref, err_lo, el)
        t_lo, t_os_lo = paired(lambda an=loose, ps=ps: [an.modes(p) for p in ps],
                               lambda el=el_lo, f=opensees: f(el), args.repeat)
        t_lo /= len(ps)
        print(f"  repeated poses, tolerance=1e-3: pinflex {t_lo * 1e3:7.2f} ms/pose on "
              f"{lres.dofs} DOFs (bound {lres.error_estimate.max():.1e}, error vs its full "
              f"mesh {np.max(np.abs(lres.frequencies_hz / full0 - 1)):.1e}, vs converged "
              f"{err_lo:.1e}); OpenSees' coarsest mesh as accurate ({el_lo} elements, "
              f"{err_os_lo:.1e}) {t_os_lo * 1e3:.2f} ms/pose -> {t_os_lo / t_lo:5.3g}x")
        stages(robot, ps, args.repeat)
        locality(robot, ps, args.repeat)

        # one-off: load + first modes (a new Robot: its caches empty), the URDF read as on
        # a first run (the disk cache of URDF facts off); then with the facts cached
        def one_off(pkg: Path = pkg) -> None:
            pinflex.modes(pinflex.load(pkg), n=N)

        saved = os.environ.get("PINFLEX_CACHE_DIR")
        os.environ["PINFLEX_CACHE_DIR"] = "off"
        r_one, r_eq1 = rounds_in_turn(one_off, lambda el=el_eq, f=opensees: f(el), args.repeat)
        t_one, t_eq1 = min(r_one), min(r_eq1)
        os.environ["PINFLEX_CACHE_DIR"] = str(tmp / "urdf-cache")
        one_off()  # writes the facts
        t_cached = best(one_off, args.repeat)
        if saved is None:
            del os.environ["PINFLEX_CACHE_DIR"]
        else:
            os.environ["PINFLEX_CACHE_DIR"] = saved
        # the ratio from its own rounds, as the repeated poses' (OpenSees' best of the other
        # rounds kept for the map's line below)
        t_eq = min(t_eq, t_eq1)
        print(f"  one-off in this process (load + modes; imports done; the URDF read, no "
              f"cache): pinflex {t_one * 1e3:7.2f} ms; OpenSees at equal accuracy "
              f"{t_eq1 * 1e3:7.2f} ms -> {t_eq1 / t_one:5.3g}x" + target(name, "one-off",
                                                                       t_eq1 / t_one)
              + f"; OpenSees on the same mesh (its time beside the repeated poses) -> "
              f"{t_os / t_one:.3g}x; with the URDF facts "
              f"cached {t_cached * 1e3:.2f} ms; " + per_round(r_one, r_eq1))
        print(new_process(pkg, call.format(n=N, el=el), args.repeat,
                          call.format(n=N, el=el_eq)))
        # map throughput, one process
        side = args.map_side
        if name == "stewart":
            grid = {"mot_1": np.linspace(-0.02, 0.02, side),
                    "mot_2": np.linspace(-0.02, 0.02, side)}
        else:
            grid = {"mot1": np.linspace(-0.15, 0.15, side),
                    "mot2": np.linspace(-0.15, 0.15, side)}
        # as a user runs it (mode tracking on, the default), then without tracking: its
        # frequencies ascending, compared with the full mesh's. The first map of the
        # process pays its one-time costs (the sizing for n=6, the closure splits met, the
        # tracker's imports); the throughput is the best of the maps after it.
        t = time.perf_counter()
        pinflex.map(robot, grid=grid, n=6, processes=1)
        rate_first = side * side / (time.perf_counter() - t)
        rounds = max(1, args.repeat)  # maps are short (0.2-0.8 s): best of as many,
        # with and without tracking in turn (the host's slow spells last seconds)
        t_track, t_plain = paired(
            lambda r=robot, g=grid: pinflex.map(r, grid=g, n=6, processes=1),
            lambda r=robot, g=grid: pinflex.map(r, grid=g, n=6, processes=1, track=False),
            rounds)
        rate, rate_plain = side * side / t_track, side * side / t_plain
        m = pinflex.map(robot, grid=grid, n=6, processes=1, track=False)
        mf = pinflex.map(robot, grid=grid, n=6, processes=1, track=False,
                         options={"reduce": False})
        ok = m.ok & mf.ok
        dev = float(np.nanmax(np.abs(m.frequencies_hz[ok] / mf.frequencies_hz[ok] - 1)))
        print(f"  map ({side}x{side} poses, 6 modes, 1 process, default options, best of "
              f"{rounds}, tracked and untracked in turn, after a first map at "
              f"{rate_first:.1f} poses/s): pinflex "
              f"{rate:7.1f} poses/s ({rate_plain:.1f} without mode tracking; max deviation "
              f"from the full mesh {dev:.1e}); OpenSees at equal accuracy ({el_eq} "
              f"elements) {1 / t_eq:7.1f} poses/s -> {rate * t_eq:5.3g}x (on the same mesh "
              f"{1 / t_os:.1f} poses/s)" + target(name, "map", rate))
        # what a map does with its poses (a chunk at a time, assembled together) against
        # the same poses one by one, both with one Analyzer (its caches warm), no tracking
        poses = [dict(zip(grid, v, strict=True)) for v in
                 zip(*(a.ravel() for a in np.meshgrid(*grid.values(), indexing="ij")),
                     strict=True)]
        an6 = pinflex.Analyzer(robot, n=6)
        an6.modes_many(poses[:32])
        t_many, t_each = paired(
            lambda a=an6, ps=poses: [a.modes_many(ps[i : i + 32]) for i in range(0, len(ps), 32)],
            lambda a=an6, ps=poses: [a.modes(p) for p in ps], rounds)
        map_stages(robot, poses, rounds)
        print(f"  the map's poses analysed 32 at a time (Analyzer.modes_many: assembled "
              f"together) {t_many / len(poses) * 1e3:.2f} ms a pose, one by one "
              f"(Analyzer.modes) {t_each / len(poses) * 1e3:.2f} ms -> "
              f"{t_each / t_many:.2f}x")
    shutil.rmtree(tmp, ignore_errors=True)
    print(host_speed(args.repeat).replace("host:", "host at the end:", 1))


if __name__ == "__main__":
    main()
