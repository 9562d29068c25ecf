"""Bad input: exit status 2, one line on stderr naming the file/key/frame, no traceback.

The same messages reach library users as PinflexError subclasses.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pinflex
from pinflex.errors import ClosureError, ConfigError, InputFileError, ModelError, PinflexError

ROBOTS = Path(__file__).resolve().parents[1] / "robots"


@pytest.fixture()
def prrr(tmp_path: Path) -> Path:
    d = tmp_path / "2prrr"
    shutil.copytree(ROBOTS / "2prrr", d)
    return d


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pinflex", *args], capture_output=True, text=True, timeout=120
    )


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))


def assert_one_line_error(proc: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for n in needles:
        assert n in lines[0], lines[0]


def test_missing_directory(tmp_path: Path) -> None:
    proc = run_cli("modes", str(tmp_path / "nope"))
    assert_one_line_error(proc, "nope")


def test_missing_flex_file(prrr: Path) -> None:
    proc = run_cli("modes", str(prrr / "robot.urdf"), "--flex", str(prrr / "missing.toml"))
    assert_one_line_error(proc, "missing.toml", "not found")


def test_closure_that_does_not_close(prrr: Path) -> None:
    # Move the platform's weld frame 5 m away: the loop cannot close.
    urdf = prrr / "robot.urdf"
    text = urdf.read_text()
    m = re.search(r'<joint name="platform_B2" type="fixed">.*?<origin xyz="([^"]+)"', text, re.S)
    assert m
    x, y, z = (float(v) for v in m.group(1).split())
    urdf.write_text(text.replace(m.group(1), f"{x + 5.0} {y} {z}", 1))
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "dummy_2", "platform_B2", "gap")
    with pytest.raises(ClosureError, match="remaining gap"):
        pinflex.modes(pinflex.load(prrr))


def test_link_with_two_parents(prrr: Path) -> None:
    urdf = prrr / "robot.urdf"
    edit(urdf, "</robot>", """  <joint name="extra" type="fixed">
    <parent link="slider_2"/>
    <child link="platform"/>
  </joint>
</robot>""")
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "platform", "two parents")
    with pytest.raises(ModelError, match="two parents"):
        pinflex.load(prrr)


@pytest.mark.parametrize(
    ("old", "new", "needles"),
    [
        ("[links.distal_2]", "[links.distal_9]", ("links.distal_9", "no link")),
        ('material = "paper_steel"', 'material = "unobtainium"', ("unobtainium", "materials")),
        ("mot2 = \"locked\"", "elbow_9 = \"locked\"", ("actuators.elbow_9",)),
        ("E = 210e9", "E = 0.0", ("E", "> 0")),
        ("rho = 4222.71", "rho = -1.0", ("rho", "> 0")),
        ("[links.proximal_1]\nsection = { shape = \"circle\", radius = 0.03 }",
         "[links.proximal_1]\nsection = { shape = \"circle\", radius = -0.03 }",
         ("links.proximal_1.section.radius", "> 0")),
        ("[links.proximal_1]\nsection = { shape = \"circle\", radius = 0.03 }",
         "[links.proximal_1]\nsection = { shape = \"hexagon\", radius = 0.03 }",
         ("hexagon", "circle")),
        # G and nu both given and 9.85 % apart (E / (2 (1 + 0.45)) = 72.4 GPa, not 79.5):
        # nu was ignored without a word
        ("G = 79.545e9", "G = 79.545e9\nnu = 0.45",
         ("materials.paper_steel", "G = 7.9545e+10 Pa and nu = 0.45 disagree", "9.85 %",
          "give one of them")),
    ],
)
def test_flex_toml_errors(prrr: Path, old: str, new: str, needles: tuple[str, ...]) -> None:
    edit(prrr / "flex.toml", old, new)
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "flex.toml", *needles)
    with pytest.raises(PinflexError):
        pinflex.modes(pinflex.load(prrr))


def test_g_and_nu_that_agree_are_accepted(prrr: Path) -> None:
    """Both given and agreeing within G_AGREE (rounded datasheet values: 0.3 against the
    0.32 of E / 2G - 1, 1.5 % in G): accepted, and G is what is used (the same answer)."""
    before = pinflex.modes(pinflex.load(prrr), n=3).frequencies_hz
    edit(prrr / "flex.toml", "G = 79.545e9", "G = 79.545e9\nnu = 0.3")
    after = pinflex.modes(pinflex.load(prrr), n=3).frequencies_hz
    assert after.tolist() == before.tolist()


def test_unknown_passive_joint(prrr: Path) -> None:
    edit(prrr / "flex.toml", "[actuators]", "[joints.elbow_9]\nstiffness = 1e4\n\n[actuators]")
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "joints.elbow_9", "no moving joint")


def test_flexible_link_with_three_attachments(prrr: Path) -> None:
    # A sensor fixed half-way along distal_1 gives that flexible link a third
    # attachment point: without `ends` it cannot be a two-node beam.
    edit(prrr / "robot.urdf", "</robot>", """  <link name="sensor">
    <inertial><mass value="0.1"/>
      <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="sensor_mount" type="fixed">
    <parent link="distal_1"/>
    <child link="sensor"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
</robot>""")
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "links.distal_1", "3 attachment point", "ends")


def test_zero_length_beam(prrr: Path) -> None:
    edit(prrr / "flex.toml", "[links.distal_1]\nsection = { shape = \"circle\", radius = 0.03 }",
         "[links.distal_1]\nsection = { shape = \"circle\", radius = 0.03 }\n"
         "ends = [\"knee_1\", \"knee_1\"]")
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "links.distal_1", "zero-length")


def test_beam_end_on_another_body(prrr: Path) -> None:
    """An end frame past a joint of the link (platform_B2: on the platform, 0.71 m beyond
    the wrist_1 revolute at distal_1's end) has no fixed place on distal_1; the beam would
    run to where it was at one configuration only. Before, such a model was analysed."""
    edit(prrr / "flex.toml", "[links.distal_1]\nsection = { shape = \"circle\", radius = 0.03 }",
         "[links.distal_1]\nsection = { shape = \"circle\", radius = 0.03 }\n"
         "ends = [\"knee_1\", \"platform_B2\"]")
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "links.distal_1.ends", "platform_B2", "does not move with link")


def test_beam_ends_on_the_link_are_accepted(prrr: Path) -> None:
    # knee_1 (its parent joint) and wrist_1 (the revolute at its far end: its origin is
    # fixed on distal_1): the beam the attachments give, the same frequencies to rounding
    before = pinflex.modes(pinflex.load(prrr), n=3).frequencies_hz
    edit(prrr / "flex.toml", "[links.distal_1]\nsection = { shape = \"circle\", radius = 0.03 }",
         "[links.distal_1]\nsection = { shape = \"circle\", radius = 0.03 }\n"
         "ends = [\"knee_1\", \"wrist_1\"]")
    after = pinflex.modes(pinflex.load(prrr), n=3).frequencies_hz
    np.testing.assert_allclose(after, before, rtol=1e-12)


def test_nothing_elastic(prrr: Path) -> None:
    """The message says what the package lacks (a flex.toml at all, or flexible links in
    it), where it goes, and names the heaviest links and the actuators to choose from."""
    (prrr / "flex.toml").unlink()
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "nothing is elastic", "no flex.toml", "[links.NAME]",
                          "section, material", "proximal_1", "(mot1, mot2)")
    (prrr / "flex.toml").write_text(
        "[materials]\nsteel = { E = 2.1e11, G = 8.1e10, rho = 7800 }\n")
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "nothing is elastic", str(prrr / "flex.toml"),
                          "makes no link flexible", "[links.NAME]", "proximal_1")
    # ... unless the command line gives an actuator some stiffness.
    proc = run_cli("modes", str(prrr), "--stiffness", "mot1=1e6,mot2=1e6", "--json")
    assert proc.returncode == 0, proc.stderr


def test_unknown_pose_and_mode_count(prrr: Path) -> None:
    assert_one_line_error(run_cli("modes", str(prrr), "--pose", "away"), "away", "home")
    with pytest.raises(ConfigError, match="mot9"):
        pinflex.modes(pinflex.load(prrr), pose={"mot9": 0.1})


def test_bad_yaml(prrr: Path) -> None:
    (prrr / "robot.yaml").write_text("closed_loop: [['dummy_2', 'nowhere']]\ntype: ['6d']\n"
                                      "name_mot: ['mot1', 'mot2']\n")
    proc = run_cli("modes", str(prrr))
    assert_one_line_error(proc, "robot.yaml", "nowhere")
    (prrr / "robot.yaml").write_text("closed_loop: [['dummy_2', 'platform_B2']]\ntype: ['7d']\n")
    with pytest.raises(ConfigError, match="7d"):
        pinflex.load(prrr)


def test_not_a_urdf(tmp_path: Path) -> None:
    f = tmp_path / "robot.urdf"
    f.write_text("<robot><link name='a'>")
    with pytest.raises(InputFileError, match="robot.urdf"):
        pinflex.load(tmp_path)


def test_check_reports_a_package_where_nothing_is_elastic(prrr: Path) -> None:
    """Spec section 3: `pinflex check` exits 0 unless the package cannot be read; a robot
    with nothing elastic is a model to report (its rigid bodies), with the reason as a
    warning, while `pinflex modes` refuses it (above)."""
    (prrr / "flex.toml").unlink()
    proc = run_cli("check", str(prrr), "--json")
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(proc.stdout)
    assert rep["links"] == [] and len(rep["bodies"]) >= 5
    assert any("nothing is elastic" in w and "no flex.toml" in w for w in rep["warnings"])


def test_a_gepetto_model_as_it_comes_says_what_to_add(third_party_dir: Path) -> None:
    """example-parallel-robots' Delta loads as it is; it has no flex.toml, so analysing it
    says so and names its links (the heaviest first: its connecting rods, 4.46 g each in
    its URDF) and its actuators (robot.yaml's name_mot)."""
    robot = pinflex.load(third_party_dir / "robot_delta")
    with pytest.raises(pinflex.PinflexError) as err:
        pinflex.modes(robot, n=3)
    msg = str(err.value)
    assert "no flex.toml" in msg and "flex= or --flex" in msg
    assert "(its links: connecting_rod2, connecting_rod1, effector" in msg
    assert msg.endswith("(mot1_rod1, mot1_rod2)")


def test_an_option_given_twice_is_refused() -> None:
    """argparse keeps the last of a repeated option without a word: two --grid options
    mapped the second joint alone (a silent wrong answer). Each single-valued option given
    twice is now one line naming both values; the repeatable ones still repeat."""
    proc = run_cli("map", "fivebar", "--grid", "mot1=-0.05:0.05:3", "--grid",
                   "mot2=-0.05:0.05:4", "-n", "2")
    assert_one_line_error(proc, "--grid is given twice", "'mot1=-0.05:0.05:3'",
                          "'mot2=-0.05:0.05:4'", "give it once", "comma-separated")
    proc = run_cli("modes", "fivebar", "-n", "3", "-n", "4")
    assert_one_line_error(proc, "-n is given twice (3, then 4)")
    proc = run_cli("modes", "fivebar", "--pose", "home", "--pose", "elbow")
    assert_one_line_error(proc, "--pose is given twice")
    proc = run_cli("modes", "fivebar", "-n", "2", "--json", "--stiffness", "mot1=1e3",
                   "--stiffness", "mot2=1e3")
    assert proc.returncode == 0, proc.stderr
    one = run_cli("modes", "fivebar", "-n", "2", "--json", "--stiffness", "mot1=1e3,mot2=1e3")
    assert json.loads(proc.stdout)["frequencies_hz"] == json.loads(one.stdout)["frequencies_hz"]
