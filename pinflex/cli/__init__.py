"""The ``pinflex`` command: one module per sub-command, wired in :mod:`pinflex.cli.main`."""

from pinflex.cli.main import command, main

__all__ = ["command", "main"]
