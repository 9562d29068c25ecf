"""``pinflex check DIR [--json]``: what the model is made of (see :mod:`pinflex.robot.report`).

Warnings are ``pinflex: warning: ...`` lines on stderr; the exit status is 0 unless the
package cannot be read (then 2 and one line, as every command).
"""

from __future__ import annotations

import argparse
import json
import logging
from typing import Any

log = logging.getLogger("pinflex")


def add_check_parser(subparsers: Any) -> None:
    """Add ``pinflex check`` to the command line."""
    c = subparsers.add_parser("check", help="what the model is made of, and likely mistakes")
    c.add_argument("robot", help="robot directory, URDF file, or bundled robot name")
    c.add_argument("--closures", help="robot.yaml (Extended URDF) path")
    c.add_argument("--flex", help="flex.toml path")
    c.add_argument("--package-dir", action="append", metavar="DIR",
                   help="another package directory meshes may come from; repeatable")
    c.add_argument("--json", action="store_true", help="one JSON object on stdout")
    c.set_defaults(run=run_check)


def run_check(args: argparse.Namespace) -> int:
    """Print the report (a table, or JSON with ``--json``) and the warnings; exit 0."""
    import pinflex
    from pinflex.robot.report import model_report, report_text

    robot = pinflex.load(args.robot, closures=args.closures, flex=args.flex,
                         package_dir=args.package_dir)
    limits_log = logging.getLogger("pinflex.robot.limits")
    level = limits_log.level
    limits_log.setLevel(logging.ERROR)  # the report lists them: each warning said once
    try:
        rep = model_report(robot)
    finally:
        limits_log.setLevel(level)
    for w in rep["warnings"]:
        log.warning("%s", w)
    print(json.dumps(rep) if args.json else report_text(rep))
    return 0
