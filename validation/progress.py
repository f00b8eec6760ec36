"""Progress bars of the long stages (a suite's cases, an ablation's jobs, a dataset's sessions and samples): tqdm.

One bar per stage, drawn in place on a terminal; nothing at all when the stream is not a terminal (logs, CI,
pipes: no line per update) or when the command got ``--no-progress`` (the caller then makes no bar).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TextIO

from tqdm import tqdm

__all__ = ["Progress", "beside_bars"]


def beside_bars(say: Callable[[str], None]) -> Callable[[str], None]:
    """``say`` (a function that prints a line on stderr) made to print beside the bars: each open bar on stderr is
    cleared first and drawn again below the line, so that a message never lands on the bar's own line."""

    def said(message: str) -> None:
        with tqdm.external_write_mode(file=sys.stderr):
            say(message)

    return said


class Progress:
    """``label:  50%|#####     | 3/6 [00:04<00:04, 0.52 it/s, failed=1]`` on one updating line.

    Parameters
    ----------
    total : int       Number of items.
    label : str       What is counted.
    stream : file     Where to draw (default stderr); not a terminal: no output.
    done : int        Items already done before this run (counted, not timed).
    """

    def __init__(self, total: int, label: str = "", stream: TextIO | None = None, done: int = 0) -> None:
        self.stream = stream or sys.stderr
        self.total = int(total)
        self.done = int(done)
        self.failed = 0
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar = tqdm(
            total=self.total,
            initial=self.done,
            desc=label,
            file=self.stream,
            disable=not tty,
            leave=True,
            dynamic_ncols=True,
            unit="item",
        )

    def advance(self, n: int = 1, failed: bool = False) -> None:
        """Count ``n`` more items (``failed`` ones are counted as done and shown); the bar closes at the total."""
        self.done += n
        if failed:
            self.failed += n
            self._bar.set_postfix(failed=self.failed, refresh=False)
        self._bar.update(n)
        if self.done >= self.total:
            self.close()

    def close(self) -> None:
        """End the bar (idempotent)."""
        self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
