"""Issue 9: bad inputs answered in one line, and the code paths that gave plausible wrong
numbers. Each test failed before its fix (the failure it guards is said in its docstring).
"""

from __future__ import annotations

import json
import logging
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from chain_robot import write_chain

import pinflex
from pinflex.cli.main import main
from pinflex.errors import AnalysisError, ConfigError, InputFileError, ModelError, PinflexError

ROBOTS = Path(__file__).resolve().parents[1] / "robots"


def copy(tmp_path: Path, name: str) -> Path:
    d = tmp_path / name
    shutil.copytree(ROBOTS / name, d)
    return d


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """Run the command line in-process: (exit status, stdout, stderr)."""
    try:
        rc = main(list(args))
    except SystemExit as exc:  # argparse's errors exit
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err


def one_line(rc: int, err: str, *needles: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], lines[0]


# ------------------------------------------------------------------ 5. the command line


@pytest.mark.parametrize("args,needle", [
    (["--elements", "0"], "--elements 0 must be a whole number >= 1"),
    (["--elements", "-3"], "--elements -3 must be a whole number >= 1"),
    (["--reduce", "-1"], "--reduce -1 must be a whole number >= 0"),
    (["-n", "x"], "-n x must be a whole number >= 1"),
    (["-n", "0"], "-n 0 must be a whole number >= 1"),
    (["--beam", "foo"], "--beam: invalid choice: 'foo' (choose from 'euler', 'timoshenko'"),
    (["--formulation", "bar"], "--formulation: invalid choice"),
    (["--stiffness", "mot1=-1"], "--stiffness mot1=-1"),
    (["--stiffness", "mot1=x"], "--stiffness mot1=x"),
    (["--pose", "mot1=nan"], "not a finite number"),
    (["--pose", "mot1=inf"], "not a finite number"),
])
def test_bad_modes_options_one_line(capsys, args, needle) -> None:
    """Before: --elements 0/-3 and --reduce -1 ran silently, -n x and --beam foo printed
    argparse's 7-line usage, --pose mot1=nan was blamed on a flexible link."""
    rc, _, err = cli(capsys, "modes", "2prrr", *args)
    one_line(rc, err, needle)


def test_stiffness_locked_on_the_command_line(capsys) -> None:
    """``--stiffness J=locked`` did not exist; locked on the CLI = locked by default."""
    rc, out, _ = cli(capsys, "modes", "fivebar", "-n", "3", "--json", "--stiffness",
                     "mot1=locked")
    rc0, out0, _ = cli(capsys, "modes", "fivebar", "-n", "3", "--json")
    assert rc == rc0 == 0
    assert json.loads(out)["frequencies_hz"] == json.loads(out0)["frequencies_hz"]


def test_frame_on_the_ground_does_not_move(capsys) -> None:
    """Before: a LinAlgError traceback."""
    for frame in ("ground", "slider_1"):  # the ground; a body held by a locked actuator
        rc, _, err = cli(capsys, "stiffness", "2prrr", "--frame", frame)
        one_line(rc, err, f"frame {frame!r} does not move")


def test_nan_wrench(capsys) -> None:
    """Before: a NaN deflection was printed."""
    rc, _, err = cli(capsys, "stiffness", "fivebar", "--frame", "tool", "--wrench",
                     "1,nan,0,0,0,0")
    one_line(rc, err, "--wrench", "six finite numbers")
    st = pinflex.stiffness(pinflex.load("fivebar"), "tool")
    with pytest.raises(AnalysisError, match="finite"):
        st.deflection(np.array([1.0, math.nan, 0, 0, 0, 0]))


def test_superelement_zero_elements_writes_nothing(capsys, tmp_path: Path) -> None:
    """Before: ``pinflex superelement --elements 0`` wrote a file."""
    out = tmp_path / "link.npz"
    rc, _, err = cli(capsys, "superelement", "2prrr", "--link", "proximal_1", "--elements",
                     "0", "--out", str(out))
    one_line(rc, err, "--elements 0")
    assert not out.exists()


def test_console_script_one_line() -> None:
    """The real console entry (a subprocess): argparse's usage is not printed."""
    proc = subprocess.run([sys.executable, "-m", "pinflex", "modes", "2prrr", "--beam", "x"],
                          capture_output=True, text=True, timeout=120)
    one_line(proc.returncode, proc.stderr, "--beam")


# ------------------------------------------------------------------ 4. values that broke the solver


@pytest.mark.parametrize("old,new,needle", [
    ("inner_radius = 0.041", "inner_radius = nan", "inner_radius = nan"),
    ("E = 70e9", "E = 1e-308", "E = 1e-308 is outside the accepted range"),
    ("E = 70e9", "E = 1e308", "E = 1e+308 is outside the accepted range"),
    ("elements = 4", "elements = 100000", "elements = 100000 is more than 10000"),
    ("mot1 = 0.0", "mot1 = nan", "must be a finite number"),
])
def test_values_that_broke_the_solver(tmp_path: Path, old, new, needle) -> None:
    """Before: NaN inner radius accepted; E = 1e-308 a zero-size array in the solver; a NaN
    pose value blamed on "the flexible link has 1 attachment point"."""
    name = "ur5flex" if "inner" in old or "E =" in old else "fivebar"
    d = copy(tmp_path, name)
    if name == "fivebar" and "E =" in old:
        old = "E = 70e9"
    edit(d / "flex.toml", old, new)
    with pytest.raises(ConfigError, match=needle.replace("+", r"\+").replace("(", r"\(")):
        pinflex.load(d)


def test_nan_pose_dict() -> None:
    with pytest.raises(ConfigError, match="mot1 = nan must be a finite number"):
        pinflex.modes(pinflex.load("fivebar"), pose={"mot1": math.nan})


def test_model_too_large_for_memory() -> None:
    """Before: a 671 GiB allocation (elements = 100000 on the command line). Links are
    sparse since, linear in memory (100000 elements: 2.4 M DOFs, about 20 GB estimated):
    10^8 elements per link (6e8 DOFs a link, 4.5 TiB estimated, whatever the machine) are
    refused before the link's nodes are made."""
    for reduce in (None, False):  # automatic reduction (per link) or the full mesh
        with pytest.raises(ModelError, match=r"has \d+ DOFs and would need about .* GiB"):
            pinflex.modes(pinflex.load(ROBOTS / "2prrr"), elements=10**8, reduce=reduce)


def test_long_chain_refused_fast(tmp_path: Path) -> None:
    """Before: a 2000-link chain ended in MemoryError inside Pinocchio (after 8 GB)."""
    write_chain(tmp_path, n=2000)
    with pytest.raises(ModelError, match="2001 links; pinflex analyses robots of up to 300"):
        pinflex.load(tmp_path)


# ------------------------------------------------------------------ 6. loops


def test_closure_of_a_frame_with_itself(tmp_path: Path) -> None:
    """Before: accepted, and the loop left open."""
    d = copy(tmp_path, "fivebar")
    text = (d / "robot.yaml").read_text()
    import yaml

    data = yaml.safe_load(text)
    a = data["closed_loop"][0][0]
    data["closed_loop"][0] = [a, a]
    (d / "robot.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=rf"closure \[{a}, {a}\] joins frame '{a}' to itself"):
        pinflex.load(d)


# ------------------------------------------------------------------ plausible wrong numbers


def test_stiffness_zero_means_free(tmp_path: Path) -> None:
    """Stiffness 0 was "locked". Now 0 is no stiffness: the joint is free (a mechanism)."""
    robot = pinflex.load("fivebar")
    locked = pinflex.modes(robot, n=3)
    assert locked.n_mechanisms == 0
    free = pinflex.modes(robot, n=3, stiffness={"mot1": 0.0})
    assert free.n_mechanisms == 1  # the linkage moves on mot1 without strain
    same = pinflex.modes(robot, n=3, stiffness={"mot1": "locked"})
    np.testing.assert_array_equal(same.frequencies_hz, locked.frequencies_hz)
    d = copy(tmp_path, "fivebar")
    edit(d / "flex.toml", 'mot1 = "locked"', "mot1 = { stiffness = 0 }")
    assert pinflex.modes(pinflex.load(d), n=3).n_mechanisms == 1


def test_actuators_may_list_any_moving_joint(tmp_path: Path) -> None:
    """[actuators] refused a joint outside name_mot; the bundled ur5flex needed a robot.yaml
    only to make its six joints actuators."""
    assert not (ROBOTS / "ur5flex" / "robot.yaml").exists()
    robot = pinflex.load(ROBOTS / "ur5flex")
    assert len(robot.actuated) == 6
    # regression check: the ur5flex frequencies with the old robot.yaml (measured before
    # the file was removed, same flex.toml): 25.23106989697129 Hz, 32.770640478225246 Hz
    f = pinflex.modes(robot, n=2, reduce=False).frequencies_hz  # the mesh as given
    np.testing.assert_allclose(f, [25.23106989697129, 32.770640478225246], rtol=1e-12)
    # the old form (name_mot in a robot.yaml) still works and gives the same
    d = copy(tmp_path, "ur5flex")
    (d / "robot.yaml").write_text("closed_loop: []\ntype: []\nname_mot: [" + ", ".join(
        robot.actuated) + "]\n")
    f2 = pinflex.modes(pinflex.load(d), n=2, reduce=False).frequencies_hz
    np.testing.assert_array_equal(f2, f)
    # a passive joint of a closed-loop robot may be locked from [actuators]
    d2 = copy(tmp_path, "fivebar")
    edit(d2 / "flex.toml", "[actuators]", '[actuators]\nelbow_1 = "locked"')
    assert "elbow_1" in pinflex.load(d2).actuated


def test_principal_stiffness_off_axis_free_direction() -> None:
    """1e6 N/m along (1,1,0)/sqrt(2), free in the other two directions: came out
    [0, 0, 5e5] (the infinity mask overwrote the finite entries). Closed form: 1e6, 0, 0."""
    from pinflex.core.solvers.statics import principal

    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    free = np.column_stack([np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0), [0.0, 0.0, 1.0]])
    k, V = principal(1e-6 * np.outer(d, d), free)
    np.testing.assert_allclose(k, [1e6, 0.0, 0.0], rtol=1e-12)
    assert abs(abs(V[:, 0] @ d) - 1.0) < 1e-12
    with pytest.raises(AnalysisError, match="negative eigenvalue"):
        principal(-1e-6 * np.eye(3))


def test_partial_pose_dict_takes_defaults_not_stale_values() -> None:
    """A warm-started Analyzer kept the previous pose's value of an actuator the pose dict
    did not name (43.70 Hz where modes gave 45.18 Hz)."""
    robot = pinflex.load("fivebar")
    an = pinflex.Analyzer(robot, n=3, warm_start=True)
    an.modes({"mot1": 0.15, "mot2": 0.05})
    res = an.modes({"mot1": 0.15})
    ref = pinflex.modes(robot, pose={"mot1": 0.15}, n=3)
    np.testing.assert_allclose(res.frequencies_hz, ref.frequencies_hz, rtol=1e-9)
    assert res.actuators == {"mot1": 0.15, "mot2": 0.0}
    assert ref.to_dict()["actuators"] == {"mot1": 0.15, "mot2": 0.0}


def test_continuous_takes_defaults_timoshenko(tmp_path: Path) -> None:
    """``beam = "continuous"`` used Euler unless the link said timoshenko, ignoring
    ``[defaults] beam = "timoshenko"``."""
    from pinflex.robot.pose import solve_pose
    from pinflex.robot.structure import structure_at

    d = copy(tmp_path, "fivebar")
    edit(d / "flex.toml", 'beam = "euler"', 'beam = "timoshenko"')
    robot = pinflex.load(d)
    s = structure_at(robot, solve_pose(robot).q, pinflex.Options(beam="continuous"))
    assert {b.theory for b in s.beams} == {"timoshenko"}


def test_warm_start_fallback_is_logged(caplog) -> None:
    """The Analyzer retried a failed warm start from the URDF zero pose without a word."""
    from pinflex.errors import ClosureError

    robot = pinflex.load("fivebar")
    an = pinflex.Analyzer(robot, n=2, warm_start=True)
    an.modes()
    an._q = an._q + 3.0  # a start from which the loop closure fails
    import pinflex.analysis as analysis

    calls = {"n": 0}
    real = analysis._modes

    def flaky(*args, **kw):
        calls["n"] += 1
        if kw.get("q0") is not None:
            raise ClosureError("closure [a, b] does not close (test)")
        return real(*args, **kw)

    analysis._modes = flaky
    try:
        with caplog.at_level(logging.WARNING, logger="pinflex"):
            an.modes()
    finally:
        analysis._modes = real
    assert any("another assembly branch" in r.getMessage() for r in caplog.records)


def test_misspelt_frame_names_the_close_ones(capsys) -> None:
    """A frame or joint name one letter off is answered with those it is close to
    (difflib), one nowhere near with the first of them; exit 2, one line."""
    rc, _, err = cli(capsys, "modes", "3t1r", "-n", "1", "--target", "platfrm:x=0.1")
    assert rc == 2
    assert err == ("pinflex: error: target: frame 'platfrm' is not in robot.urdf (did you "
                   "mean 'platform' or 'platform_D4' or 'platform_D3'?)\n")
    rc, _, err = cli(capsys, "modes", "3t1r", "-n", "1", "--target", "zzz:x=0.1")
    assert rc == 2
    assert "frame 'zzz' is not in robot.urdf (frames include: bar_a_1, " in err
    # a joint the same way
    rc, _, err = cli(capsys, "modes", "3t1r", "-n", "1", "--stiffness", "mot_1=locked")
    assert rc == 2
    assert err == ("pinflex: error: stiffness: 'mot_1' is not a moving joint of robot.urdf "
                   "(did you mean 'mot1' or 'mp_1' or 'mot4'?)\n")


def test_pose_outside_urdf_limits_warns(capsys) -> None:
    rc, _, err = cli(capsys, "modes", "2prrr", "-n", "1", "--pose", "mot1=0.7")
    assert rc == 0
    assert "pinflex: warning: pose 'custom' (mot1=0.7, mot2=0): robot.urdf: joint 'mot1' at " \
           "0.7 m is outside its limits [-0.5, 0.5]" in err


# ------------------------------------------------------------------ pinflex check


def test_check_json_contract(capsys) -> None:
    rc, out, err = cli(capsys, "check", "2prrr", "--json")
    assert rc == 0
    rep = json.loads(out)
    assert rep["robot"] == "2prrr"
    for key in ("links", "bodies", "warnings", "joints", "closures", "actuators",
                "mechanism_modes"):
        assert key in rep
    link = {ln["name"]: ln for ln in rep["links"]}["proximal_1"]
    for key in ("name", "length", "section", "elements", "beam", "mass", "urdf_mass"):
        assert key in link
    # closed form: circle r = 0.03 m (flex.toml), L = 1 m: A = pi r^2, Iy = Iz = pi r^4 / 4
    r = 0.03
    assert link["section"]["A"] == pytest.approx(math.pi * r * r, rel=1e-12)
    assert link["section"]["Iy"] == pytest.approx(math.pi * r**4 / 4, rel=1e-12)
    assert link["section"]["J"] == pytest.approx(math.pi * r**4 / 2, rel=1e-12)
    assert link["section"]["source"] == "flex.toml circle r=0.03"
    assert link["length"] == pytest.approx(1.0, rel=1e-9)
    # rho A L with rho = 4222.71 kg/m^3 (2prrr flex.toml)
    assert link["mass"] == pytest.approx(4222.71 * math.pi * r * r, rel=1e-12)
    assert rep["mechanism_modes"] == 3  # as `pinflex modes 2prrr` reports
    assert [a["locked"] for a in rep["actuators"]] == [True, True]
    assert err == ""  # the bundled 2prrr has nothing to warn about


def test_check_warns_on_mass_mismatch(capsys, tmp_path: Path) -> None:
    d = copy(tmp_path, "2prrr")
    edit(d / "flex.toml", "rho = 4222.71", "rho = 7800")
    rc, out, err = cli(capsys, "check", str(d))
    assert rc == 0 and out
    lines = err.splitlines()
    assert lines and all(ln.startswith("pinflex: warning: ") for ln in lines)
    assert "differs from the URDF inertial mass" in lines[0]


def test_check_warns_on_heavy_bodies(capsys, third_party_dir: Path, tmp_path: Path) -> None:
    """The Gepetto 5-bar's 654-t marker spheres (shared/third_party)."""
    from test_third_party import write_flex

    d = tmp_path / "g5"
    shutil.copytree(third_party_dir / "5bar_linkage", d)
    write_flex(d / "flex.toml", "5bar_linkage")
    rc, _, err = cli(capsys, "check", str(d), "--json")
    assert rc == 0
    assert "pinflex: warning: body sphere: 6.545e+05 kg is" in err


def test_check_unreadable_package(capsys, tmp_path: Path) -> None:
    rc, _, err = cli(capsys, "check", str(tmp_path / "nope"))
    one_line(rc, err, "nope")


def test_errors_are_pinflex_errors() -> None:
    for cls in (InputFileError, ConfigError, ModelError, AnalysisError):
        assert issubclass(cls, PinflexError)


def test_link_without_a_frame_keeps_its_mass_or_is_refused() -> None:
    """A massive link whose body frame is missing from the Pinocchio model (a model not
    built from the URDF) was silently dropped with its mass. White-box: the frame-id cache
    is made to miss the 100 kg platform of the 2-PRRR."""
    from pinflex.robot.pose import solve_pose
    from pinflex.robot.structure import structure_at
    from pinflex.robot.topology import joint_frames

    robot = pinflex.load("2prrr")
    q = solve_pose(robot).q
    joint_frames(robot)  # fills the cache (the structure's plan is built from it)
    body_ids, joint_ids = robot.cache["frame_ids"]
    body_ids = {**body_ids, "platform": len(robot.model.frames) + 5}
    robot.cache["frame_ids"] = (body_ids, joint_ids)
    with pytest.raises(ModelError, match="link 'platform' carries 100 kg but has no frame"):
        structure_at(robot, q)


def test_passive_joint_locked_in_flex_toml(tmp_path: Path) -> None:
    """``[joints.X] stiffness = "locked"`` was refused (a number was required). Locking a
    passive joint adds a constraint: no frequency goes down (Rayleigh's theorem)."""
    base = pinflex.modes(pinflex.load("fivebar"), n=4).frequencies_hz
    d = copy(tmp_path, "fivebar")
    edit(d / "flex.toml", "[actuators]", '[joints.elbow_1]\nstiffness = "locked"\n\n[actuators]')
    f = pinflex.modes(pinflex.load(d), n=4).frequencies_hz
    assert np.all(f >= base * (1 - 1e-9)) and np.any(f > base * (1 + 1e-3))
