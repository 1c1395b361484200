"""One-line progress reports for long jobs (stderr, so stdout stays clean for results)."""

from __future__ import annotations

import sys
import time


class Progress:
    """Throttled progress lines of one job, each stamped with the seconds since it started.

    ``Progress("calibrate").step("data set", 300, 1054)`` prints
    ``[calibrate   12.3 s] data set 300/1054`` (at most every ``every`` seconds unless final).

    Parameters
    ----------
    job : str
        Name shown at the start of each line.
    stream : file-like, optional
        Where the lines go (default stderr).
    every : float
        Minimum seconds between two reports that are not final.
    """

    def __init__(self, job: str, stream=None, every: float = 0.5):
        self.job = job
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.every = every
        self._last = -1e9

    def elapsed(self) -> float:
        """Return the seconds since this job's progress started."""
        return time.perf_counter() - self.t0

    def say(self, text: str) -> None:
        """Print ``text`` now, stamped with the job name and elapsed time."""
        print(f"[{self.job} {self.elapsed():6.1f} s] {text}", file=self.stream, flush=True)
        self._last = self.elapsed()

    def step_text(self, text: str) -> None:
        """Report ``text`` unless the last report was under ``every`` seconds ago."""
        if self.elapsed() - self._last >= self.every or text.endswith(")"):
            self.say(text)

    def step(self, what: str, done: int, total: int) -> None:
        """Report ``done``/``total`` of ``what``, throttled unless ``done`` reached ``total``."""
        if done >= total or self.elapsed() - self._last >= self.every:
            self.say(f"{what} {done}/{total}")

    def bar(self, what: str, done: int, total: int, seconds: float, width: int = 30) -> None:
        """Report a progress bar with rate and ETA, throttled unless ``done`` reached ``total``.

        For example ``scenarios [#####.....] 300/1000 12.5/s ETA 56 s``; ``seconds`` is the
        time the ``done`` items took, from which the rate is computed.
        """
        if done < total and self.elapsed() - self._last < self.every:
            return
        rate = done / seconds if seconds > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("inf")
        filled = int(width * done / total) if total else width
        self.say(f"{what} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} "
                 f"{rate:.2f}/s ETA {eta:.0f} s")
