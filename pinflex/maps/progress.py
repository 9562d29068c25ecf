"""The progress bar of a map, drawn by tqdm: in a terminal, in a notebook, and in a log.

Where it is drawn decides how:

- a terminal (the stream is a tty): one line redrawn in place (a carriage return) at most 5
  times a second; log records (any console handler of the root logger) are printed above
  the bar instead of tearing it (:func:`tqdm.contrib.logging.logging_redirect_tqdm`);
- a Jupyter notebook: tqdm's notebook widget (``tqdm.autonotebook``; without ipywidgets tqdm
  falls back to the text bar, which notebooks also redraw in place);
- anything else (stderr redirected to a log file, CI): whole lines, ASCII only, one when the
  map starts, then at most one every ``interval`` seconds, and one at the end; never a
  carriage return, so a log stays one line per report.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from types import TracebackType
from typing import Any, TextIO

from tqdm.std import TqdmExperimentalWarning
from tqdm.std import tqdm as std_tqdm

with warnings.catch_warnings():  # "notebook mode" is what is wanted in a notebook
    warnings.simplefilter("ignore", TqdmExperimentalWarning)
    from tqdm.autonotebook import tqdm as auto_tqdm  # the widget in Jupyter, else std_tqdm

LOG_INTERVAL = 10.0
"""Seconds between two progress lines in a log (a stream that is not a terminal)."""


class _Bar(std_tqdm):
    """tqdm's text bar without its monitor thread (map workers are forked while it draws)."""

    monitor_interval = 0


def _in_notebook() -> bool:
    return "ipykernel.zmqshell" in sys.modules or "IPython.utils._process_emscripten" in \
        sys.modules


class _Lines:
    """A stream for tqdm that turns each redraw (carriage return + text) into a line."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self._last = ""

    def write(self, s: str) -> int:
        text = s.replace("\r", "").rstrip()
        if text and text != self._last:
            self.stream.write(text + "\n")
            self._last = text
        return len(s)

    def flush(self) -> None:
        self.stream.flush()


class Progress:
    """A map's progress bar: poses done, poses/s and the time left (see the module docstring).

    Use it as a context manager (or call :meth:`close`).

    Args:
        total: poses to compute.
        enabled: draw at all (nothing is drawn for ``total == 0``).
        stream: where (default: sys.stderr, or the notebook widget in a notebook).
        interval: seconds between two lines in a log [s] (default :data:`LOG_INTERVAL`).

    """

    def __init__(self, total: int, enabled: bool, stream: TextIO | None = None,
                 interval: float = LOG_INTERVAL) -> None:
        self.total = int(total)
        self.enabled = bool(enabled) and self.total > 0
        self.count = 0
        self._redirect: contextlib.ExitStack | None = None
        self._bar: Any = None
        if not self.enabled:
            return
        common: dict[str, Any] = {"total": self.total, "desc": "pinflex map",
                                  "unit": " poses", "leave": True, "dynamic_ncols": True}
        if stream is None and auto_tqdm is not std_tqdm:  # the notebook widget
            self._bar = auto_tqdm(**common)
            return
        out = stream if stream is not None else sys.stderr
        isatty = getattr(out, "isatty", None)
        if (callable(isatty) and isatty()) or (stream is None and _in_notebook()):
            self._bar = _Bar(file=out, mininterval=0.2, **common)
            if stream is None:  # log records above the bar, not through it
                # imported here: tqdm.contrib imports tqdm.auto and so asyncio (60 ms of a
                # first map), which a map drawn elsewhere does not need
                from tqdm.contrib.logging import logging_redirect_tqdm

                self._redirect = contextlib.ExitStack()
                self._redirect.enter_context(logging_redirect_tqdm(tqdm_class=_Bar))
        else:
            common["dynamic_ncols"] = False
            self._bar = _Bar(file=_Lines(out), mininterval=interval, ascii=True, ncols=80,
                             **common)

    def update(self, k: int = 1) -> None:
        """Count ``k`` more poses."""
        self.count += k
        if self._bar is not None:
            self._bar.update(k)

    def close(self) -> None:
        """Draw the last state and end the bar (idempotent)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._redirect is not None:
            self._redirect.close()
            self._redirect = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
