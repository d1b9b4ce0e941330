"""Progress logging of long jobs: one :mod:`logging` format for every jampy job log.

Every line reads ``[HH:MM:SS +elapsed s] label: message``, the elapsed time counted
from the start of the job. :func:`job_logger` attaches the format to a text stream
(the Snakemake rule's ``log:`` file, or stderr).
"""

from __future__ import annotations

import itertools
import logging
import sys
import time

FORMAT = "[%(asctime)s +%(elapsed)8.1fs] %(label)s: %(message)s"
DATEFMT = "%H:%M:%S"
_ids = itertools.count()


class _Elapsed(logging.Filter):
    def __init__(self, label: str):
        super().__init__()
        self.t0 = time.perf_counter()
        self.label = label

    def filter(self, record):
        record.elapsed = time.perf_counter() - self.t0
        record.label = self.label
        return True


def job_logger(stream=None, label: str = "jampy") -> logging.Logger:
    """A logger writing ``[time +elapsed] label: message`` lines to ``stream`` (default stderr)."""
    lg = logging.getLogger(f"jampy.job.{next(_ids)}")
    lg.setLevel(logging.INFO)
    lg.propagate = False
    h = logging.StreamHandler(stream or sys.stderr)
    h.setFormatter(logging.Formatter(FORMAT, DATEFMT))
    h.addFilter(_Elapsed(label))
    lg.addHandler(h)
    return lg


def eta_text(done: float, total: float, elapsed: float) -> str:
    """``rate/s, ETA s`` of a job ``done`` of ``total`` units into it, ``elapsed`` seconds in."""
    if done <= 0 or elapsed <= 0:
        return ""
    rate = done / elapsed
    return f"{rate:.3g}/s, ETA {max(total - done, 0) / rate:.0f} s"


#: a long loop logs its progress at least this often (seconds), and at every tenth of the work
PROGRESS_EVERY_S = 60.0


class Progress:
    """When a loop of ``total`` units should log: at every ``total // parts`` units and whenever
    :data:`PROGRESS_EVERY_S` seconds have passed since the last line (an N = 2500 window frame takes
    ~20 s, so a tenth of 201 frames would otherwise be ~7 min of silence)."""

    def __init__(self, total: int, parts: int = 10, every_s: float = PROGRESS_EVERY_S):
        self.total, self.step, self.every_s = total, max(1, total // parts), every_s
        self.t0 = self.last = time.perf_counter()

    def due(self, done: int) -> bool:
        now = time.perf_counter()
        if done % self.step == 0 or done == self.total or now - self.last >= self.every_s:
            self.last = now
            return True
        return False

    def text(self, done: int) -> str:
        el = time.perf_counter() - self.t0
        return f"{done}/{self.total} ({el:.1f} s; {eta_text(done, self.total, el)})"


def as_logger(log, label: str) -> logging.Logger:
    """``log`` if it is already a logger, else a :func:`job_logger` on that stream."""
    return log if isinstance(log, logging.Logger) else job_logger(log, label)


def open_log(path=None):
    """The progress log ``path`` opened for appending (its folder made), or without a path stderr (left open):
    a context manager giving the text stream a job logs to."""
    import contextlib
    from pathlib import Path

    if path is None:
        return contextlib.nullcontext(sys.stderr)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return open(path, "a")
