"""Observers of a run, as in libcosim: each is told when the run starts, gets every row as it
comes, and is told how the run ended.  ``harness.run(..., observers=[...])`` calls them; the
command line's result files and progress bar are observers (docs/interface.md, "Result
files"; docs/python-api.md).

    CsvWriter(out)        DIR/results.csv, streamed, whole rows, flushed every 0.5 s at most
    LiveMetrics(out, ...) DIR/metrics.json, "unfinished" at each flush, final at the end
    ProgressBar(enabled)  a one-line progress bar on stderr
"""
import csv
import json
import math
import sys
import time
from pathlib import Path

from harness.core.metrics import run_metrics

UNFINISHED = ("unfinished: the process stopped before the run ended (killed?); the files hold "
              "the rows up to last_time")


class Observer:
    """What an observer of a run is told; each method does nothing here."""

    def started(self, start):
        """Before the first row; `start` is a harness.core.result.RunStart."""

    def observed(self, t, values):
        """One row: time `t` [s] and the values of ``start.columns`` (the engine's array:
        copy what is kept)."""

    def finished(self, result):
        """After the last row, however the run ended; `result` is the run's Result."""


class CsvWriter(Observer):
    """Write the rows to DIR/results.csv as they come: a ``time`` column, then one per
    recorded column; whole rows only, in one write at least every `flush_every_s`.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Created when missing.
    flush_every_s : float
        The longest wall time rows wait in memory [s].
    on_flush : callable, optional
        ``on_flush(rows, last_time)`` after each flush: the rows on disk and the time of the
        last one (a LiveMetrics' ``flushed``, so metrics.json says what results.csv holds).
    """

    def __init__(self, out_dir, flush_every_s=0.5, on_flush=None):
        self.dir = Path(out_dir)
        self.path = self.dir / "results.csv"
        self.flush_every_s, self.on_flush = flush_every_s, on_flush
        self.rows, self.last_time = 0, None
        self._pending, self._file = [], None

    def started(self, start):
        self.dir.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="")
        csv.writer(self._file).writerow(["time", *start.columns])
        self.flush()

    def observed(self, t, values):
        self._pending.append(",".join([repr(float(t))] + [repr(float(v)) for v in values]))
        self.rows += 1
        self.last_time = float(t)
        if time.monotonic() - self._last_flush >= self.flush_every_s:
            self.flush()

    def flush(self):
        """The rows in memory to disk in one write."""
        if self._pending:
            self._file.write("\r\n".join(self._pending) + "\r\n")
            self._pending.clear()
        self._file.flush()
        self._last_flush = time.monotonic()
        if self.on_flush is not None:
            self.on_flush(self.rows, self.last_time)

    def finished(self, result):
        self.flush()
        self._file.close()


class LiveMetrics(Observer):
    """DIR/metrics.json while the run goes on and after it: `info`, the figures of the rows
    so far (harness.core.metrics.run_metrics) and ``ended``, "unfinished" until the run ends.
    The file is replaced whole, never half-written; JSON has no NaN, so NaN is null.

    Parameters
    ----------
    out_dir : str or pathlib.Path
    info : dict, optional
        What metrics.json says besides the figures (engine, step, settings, ...).
    """

    def __init__(self, out_dir, info=None):
        self.dir, self.info = Path(out_dir), dict(info or {})
        self.metrics = None     # the final metrics.json, once written
        self.start = None       # the run's RunStart, once started

    def started(self, start):
        self.start = start
        self.dir.mkdir(parents=True, exist_ok=True)
        self.flushed(0, None)

    def flushed(self, rows, last_time):
        """Write metrics.json of the first `rows` rows, saying the run is unfinished (nothing
        before the run has started: a writer listed before this observer flushes first)."""
        if self.start is None:
            return
        partial = self.start.so_far(rows, UNFINISHED)
        self._write({**self.info, "ended": UNFINISHED, **run_metrics(partial)})

    def finished(self, result):
        self.metrics = self._write({**self.info, **result.info,
                                    "master": result.start.algorithm, "wall_s": result.wall_s,
                                    "ended": result.ended, **run_metrics(result)})

    def _write(self, metrics):
        tmp = self.dir / "metrics.json.tmp"
        tmp.write_text(json.dumps(_finite(metrics), indent=2) + "\n")
        tmp.replace(self.dir / "metrics.json")
        return metrics


def _finite(obj):
    """JSON has no NaN/inf: write them as null."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


class ProgressBar(Observer):
    """A one-line progress bar on stderr, redrawn at most 5 times a second.

    Parameters
    ----------
    enabled : bool
        Draw it (the command line: when stderr is a terminal and not --no-progress).
    stream : file, optional
        Where it is drawn (stderr).
    """

    def __init__(self, enabled=True, stream=None):
        self.enabled, self.stream = enabled, stream or sys.stderr
        self._last = 0.0

    def started(self, start):
        self.start, self._k = start, -1

    def observed(self, t, values):
        self._k += 1
        now = time.monotonic()
        n = self.start.steps
        if not self.enabled or (now - self._last < 0.2 and self._k < n):
            return
        self._last = now
        done = int(30 * self._k / n)
        self.stream.write(f"\r[{'#' * done}{'.' * (30 - done)}] {100 * self._k / n:5.1f} %  "
                          f"t = {t:7.3f} s")
        if self._k == n:
            self.stream.write("\n")
        self.stream.flush()
