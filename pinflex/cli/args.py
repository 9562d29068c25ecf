"""Command-line parsing with the error contract: one line on stderr, exit status 2.

:class:`Parser` replaces argparse's usage dump by one line naming the option and the valid
choices (every subparser inherits it); :func:`count` and :func:`stiffness_pairs` validate
values with the same rules as flex.toml and :class:`pinflex.Options`.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Callable
from typing import Any, NoReturn

from pinflex.errors import ConfigError, PinflexError
from pinflex.io.package import MAX_POSE, MAX_STIFFNESS
from pinflex.options import LOCKED, JointStiffness, check_count, check_stiffness


class MessageFormatter(logging.Formatter):
    """``pinflex: warning: ...`` for warnings and errors, ``pinflex: ...`` for information."""

    def format(self, record: logging.LogRecord) -> str:
        """One line: the message with its level for warnings."""
        msg = " ".join(record.getMessage().split())
        if record.levelno >= logging.WARNING:
            return f"pinflex: {record.levelname.lower()}: {msg}"
        return f"pinflex: {msg}"


class _Handler(logging.StreamHandler):
    """The command line's handler (one per process, replaced on each main())."""


def setup_logging(verbose: bool) -> None:
    """Send the library's log records to stderr as one ``pinflex: ...`` line each."""
    logger = logging.getLogger("pinflex")
    for h in list(logger.handlers):
        if isinstance(h, _Handler):
            logger.removeHandler(h)
    handler = _Handler(sys.stderr)
    handler.setFormatter(MessageFormatter())
    logger.addHandler(handler)
    logger.setLevel(logging.INFO if verbose else logging.WARNING)


_GIVEN = "_options_given"
"""The namespace attribute where :class:`_Once` records the options given."""


class _Once(argparse.Action):
    """argparse's ``store``, but an option given twice is an error.

    argparse keeps the last value without a word: ``--grid mot1=.. --grid mot2=..`` mapped
    over mot2 alone, a silent wrong answer. Options meant to be repeated say so
    (``action="append"``: ``--stiffness``, ``--package-dir``).
    """

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        given = namespace.__dict__.setdefault(_GIVEN, {})
        if option_string is not None and self.dest in given:
            lists = (" (its items in one, comma-separated)"
                     if "=" in str(values) and "=" in str(given[self.dest]) else "")
            parser.error(f"{option_string} is given twice ({given[self.dest]!r}, then "
                         f"{values!r}): give it once{lists}")
        given[self.dest] = values
        setattr(namespace, self.dest, values)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line ``pinflex: error: ...`` and exit 2.

    A single-valued option given twice is one of them (:class:`_Once`); subparsers are
    Parsers too.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.register("action", None, _Once)
        self.register("action", "store", _Once)

    def error(self, message: str) -> NoReturn:
        """Print one line naming the option (and its valid choices) and exit with 2."""
        msg = " ".join(message.split())
        if msg.startswith("argument "):
            opt, _, rest = msg[len("argument "):].partition(": ")
            msg = rest if rest.startswith(opt.split("/")[-1]) else f"{opt}: {rest}"
        sys.stderr.write(f"pinflex: error: {msg} (see {self.prog} --help)\n")
        sys.exit(2)


def count(option: str, minimum: int) -> Callable[[str], int]:
    """An argparse ``type`` for a whole number >= ``minimum`` (the rule of Options/flex.toml)."""
    def parse(text: str) -> int:
        try:
            value: object = int(text)
        except ValueError:
            value = text
        try:
            return check_count(value, option, minimum)
        except ConfigError:
            raise argparse.ArgumentTypeError(
                f"{option} {text} must be a whole number >= {minimum}") from None
    parse.__name__ = "whole number"
    return parse


def stiffness_pairs(items: list[str], option: str = "--stiffness") -> dict[str, JointStiffness]:
    """``JOINT=K`` or ``JOINT=locked`` items -> {joint: value}; 0 means free (no stiffness).

    Raises:
        PinflexError: an item that is not NAME=VALUE, a value neither a number >= 0 nor
            "locked".
    """
    out: dict[str, JointStiffness] = {}
    for text in items:
        for item in text.split(","):
            if "=" not in item:
                raise PinflexError(f"{option} {item!r} is not JOINT=K or JOINT=locked")
            k, v = (s.strip() for s in item.split("=", 1))
            value: object = LOCKED if v.lower() == LOCKED else None
            if value is None:
                try:
                    value = float(v)
                except ValueError:
                    value = v
            try:
                out[k] = check_stiffness(k, value, what=option)
            except ConfigError:
                raise ConfigError(f"{option} {k}={v}: give a number from 0 (free) to "
                                  f"{MAX_STIFFNESS:g} [N/m or N m/rad] or \"locked\"") from None
    return out


def value_pairs(text: str, option: str) -> dict[str, float]:
    """``NAME=VALUE,NAME=VALUE`` -> {name: value} [m or rad], for ``--pose`` and ``--target``.

    Raises:
        ConfigError: an item that is not NAME=VALUE or has no name, a value that is not a
            finite number of at most :data:`~pinflex.io.package.MAX_POSE` in size.
    """
    out: dict[str, float] = {}
    for item in text.split(","):
        k, sep, v = (s.strip() for s in item.partition("="))
        if not sep:
            raise ConfigError(f"{option}: {item!r} is not NAME=VALUE")
        if not k:
            raise ConfigError(f"{option} {text!r}: an item without a joint name: give "
                              f"joint=value,joint=value")
        try:
            x = float(v)
        except ValueError:
            raise ConfigError(f"{option}: {v!r} (for {k!r}) is not a number") from None
        if not math.isfinite(x) or abs(x) > MAX_POSE:
            raise ConfigError(f"{option}: {v!r} (for {k!r}) is not a finite number of at most "
                              f"{MAX_POSE:g} in size")
        out[k] = x
    return out


def pose_arg(text: str | None) -> str | dict[str, float] | None:
    """``--pose``: a pose name of flex.toml (or None), or ``joint=value,...`` as a dict."""
    if text is None or "=" not in text:
        return text
    return value_pairs(text, "--pose")
