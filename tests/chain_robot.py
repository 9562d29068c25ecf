"""A generated robot package: a serial chain of revolute links, too long for pinflex.

Used by tests/test_trust.py and benchmarks/bad_inputs.py (which put this directory on
sys.path) to check that an oversized robot is refused fast and in one line.
"""

from __future__ import annotations

from pathlib import Path


def write_chain(directory: Path, n: int = 2000) -> Path:
    """Write ``robot.urdf``: link ``l0`` then ``n`` revolute links of 1 kg, 0.1 m apart.

    Args:
        directory: the package directory (created if missing).
        n: number of moving links (the URDF has ``n + 1``).

    Returns:
        ``directory``.
    """
    directory.mkdir(parents=True, exist_ok=True)
    body = ['<robot name="chain">', '<link name="l0"/>']
    for i in range(1, n + 1):
        body.append(f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="1e-3" '
                    f'iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>')
        body.append(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/>'
                    f'<child link="l{i}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>'
                    f'<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')
    (directory / "robot.urdf").write_text("\n".join(body) + "</robot>\n")
    return directory
