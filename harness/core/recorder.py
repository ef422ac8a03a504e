"""The result files of a run (docs/interface.md, "Result files"): results.csv streamed while
the run goes on, and metrics.json with the RMSE of the tracking errors and how the run ended.
"""
import csv
import json
import math
import time
from pathlib import Path

from harness.core.errors import CosimError
from harness.core.tracking import RunningRmse, missing_columns

UNFINISHED = ("unfinished: the process stopped before the run ended (killed?); the files hold "
              "the rows up to last_time")


class ResultWriter:
    """Write rows to DIR/results.csv as they come, whole rows only, at least every
    flush_every_s, and accumulate the RMSE of the tracking errors.  metrics.json is written at
    each flush too, saying the run is unfinished, so a killed run leaves both files readable.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Created when missing.
    columns : sequence of str
        The ``fmu.variable`` name of each value of a row.
    tracking : sequence of harness.core.tracking.Tracked
        The tracked quantities; their columns must be among `columns`.
    info : dict
        What metrics.json says besides the figures of the run (engine, step, ...).
    flush_every_s : float
        The longest wall time rows wait in memory [s].
    """

    def __init__(self, out_dir, columns, tracking, info=None, flush_every_s=0.5):
        self.columns = list(columns)
        missing = missing_columns(self.columns, tracking)
        if missing:
            raise CosimError(f"the tracked column {missing[0]} is not an output of the system; "
                             f"its outputs are {', '.join(self.columns)}")
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.info = dict(info or {})
        self.tracking = RunningRmse(self.columns, tracking)
        self.rows = 0
        self.last_time = None
        self._pending = []      # formatted rows not yet on disk
        self._file = open(self.dir / "results.csv", "w", newline="")
        csv.writer(self._file).writerow(["time"] + self.columns)
        self._flush_every = flush_every_s
        self.flush()

    def append(self, t, values):
        """One row: the time t and the values of `columns`."""
        self._pending.append(",".join([repr(float(t))] + [repr(float(v)) for v in values]))
        self.tracking.add(values)
        self.rows += 1
        self.last_time = float(t)
        if time.monotonic() - self._last_flush >= self._flush_every:
            self.flush()

    def flush(self):
        """Rows to disk in one write, then metrics.json as of now (marked unfinished)."""
        if self._pending:
            self._file.write("\r\n".join(self._pending) + "\r\n")
            self._pending.clear()
        self._file.flush()
        self._write_metrics({**self.info, "ended": UNFINISHED})
        self._last_flush = time.monotonic()

    def rmse(self):
        """{error: RMSE} of the true tracking errors of the rows so far."""
        return self.tracking.true()

    def close(self, metrics):
        """Write the last rows, close results.csv and write the final metrics.json (info,
        metrics, rmse, rows, end time)."""
        self.flush()
        self._file.close()
        return self._write_metrics({**self.info, **metrics})

    def _write_metrics(self, metrics):
        full = dict(metrics)
        full["rmse"] = self.rmse()
        full["tracking"] = {t.error: t.describe() for t in self.tracking.tracking}
        measured = self.tracking.measured()
        if measured:
            full["rmse_measured"] = measured
        full["rows"] = self.rows
        full["last_time"] = self.last_time
        tmp = self.dir / "metrics.json.tmp"
        tmp.write_text(json.dumps(_finite(full), indent=2) + "\n")
        tmp.replace(self.dir / "metrics.json")     # never a half-written metrics.json
        return full


def _finite(obj):
    """JSON has no NaN/inf: write them as null."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def rmse_table(rmse, reference_rows):
    """The run's RMSE ({error: value}) beside reference rows ({label: (value, ...)}, in the
    order of `rmse`), as text."""
    names = list(rmse)
    lines = [f"{'controller':28s} " + " ".join(f"{name:>8s}" for name in names)]
    for label, values in reference_rows.items():
        lines.append(f"{label:28s} " + " ".join(f"{v:8.4f}" for v in values[:len(names)]))
    lines.append(f"{'this run':28s} " + " ".join(
        f"{rmse[k]:8.4f}" if rmse[k] is not None and math.isfinite(rmse[k]) else f"{'nan':>8s}"
        for k in names))
    return "\n".join(lines)
