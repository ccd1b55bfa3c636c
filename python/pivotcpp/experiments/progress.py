"""The progress protocol between a driver and the command line.

A driver accepts ``progress: Optional[Progress]`` and, when it is not None, calls
``progress(t_now, t_total)`` with the simulated time reached and the planned length of the
walk in seconds (e.g. walk.timeout_s, or the graph's planned duration; it may change between
calls). Calling it every control tick is fine: the bar redraws at most ten times a second.
"""

from __future__ import annotations

import sys
from typing import Callable

Progress = Callable[[float, float], None]

__all__ = ["Progress", "SimTimeBar"]


class SimTimeBar:
    """A tqdm bar over simulated seconds; a ``Progress`` callable. Use as a context manager."""

    def __init__(self, desc: str, enabled: bool = True):
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=1.0, desc=desc, unit="s sim", file=sys.stderr, leave=True,
                             mininterval=0.1, bar_format="{desc}: {percentage:3.0f}%|{bar}| "
                             "{n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}]")
        self.t_now = 0.0
        self.t_total = 0.0

    def __call__(self, t_now: float, t_total: float) -> None:
        self.t_now, self.t_total = float(t_now), max(float(t_total), float(t_now))
        if self._bar is None:
            return
        if self._bar.total != self.t_total:
            self._bar.total = self.t_total
        self._bar.update(self.t_now - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> SimTimeBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

