"""``python -m pinflex ...``: the same as the ``pinflex`` command."""

from pinflex.cli.main import command

if __name__ == "__main__":
    raise SystemExit(command())
