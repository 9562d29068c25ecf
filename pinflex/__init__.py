"""pinflex: elastodynamics of parallel kinematic machines on Pinocchio.

The pipeline is ``robot = load(dir)`` -> ``result = modes(robot, pose)``; see
:func:`load`, :func:`modes`, :func:`assemble_at` and :func:`solve_pose` (many poses at
once: :func:`solve_poses`), and ``docs/layout.md`` for where each concept lives.
"""

__version__ = "0.1.0"

import gc as _gc

# Importing pinflex imports numpy, scipy, pinocchio and yaml: hundreds of thousands of
# objects, none of them garbage, that the cyclic collector would otherwise scan again and
# again while they are made (50-120 ms of a 430-500 ms import on the development machine).
# Its collections are held off until the imports are done, and its state is then
# restored as found. Re-enabled as such, it would at once collect its young generation,
# all that the imports made (a 44 ms collection at the end of a 0.63 s import, seen with
# gc.callbacks): the objects are first put with the oldest (gc.freeze, then gc.unfreeze,
# which resets the young generation's count), where they wait for the next full
# collection, as long-lived objects do, or for the ``pinflex`` command's gc.freeze
# (pinflex.cli.main). So do the process's young objects made before the import: their
# garbage waits for that full collection too (in a new process it came once about 93 k
# more objects had been kept). Not done if objects were frozen before (unfreezing would
# release them), nor when the collector was off.
_collecting = _gc.isenabled()
_gc.disable()
try:
    from pinflex.analysis import Analyzer, assemble_at, modes, stiffness, stiffness_of
    from pinflex.errors import PinflexError
    from pinflex.maps.mapping import MapResult, map  # noqa: A004 - the name users expect
    from pinflex.maps.reader import read_map
    from pinflex.options import Options
    from pinflex.results import ModalResult
    from pinflex.robot.bundled import bundled_robots
    from pinflex.robot.from_pinocchio import from_pinocchio
    from pinflex.robot.pose import Target, solve_pose, solve_poses
    from pinflex.robot.robot import Robot, load
finally:
    if _collecting:
        if not _gc.get_freeze_count():
            _gc.freeze()
            _gc.unfreeze()
        _gc.enable()
del _collecting, _gc

__all__ = [
    "Analyzer",
    "MapResult",
    "ModalResult",
    "Options",
    "PinflexError",
    "Robot",
    "Target",
    "assemble_at",
    "bundled_robots",
    "from_pinocchio",
    "load",
    "map",
    "modes",
    "read_map",
    "solve_pose",
    "solve_poses",
    "stiffness",
    "stiffness_of",
]
