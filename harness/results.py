"""Result files of the harness (INTERFACE.md): results.csv streamed during the run, and
metrics.json with the RMSE table and how the run ended."""
import csv
import json
import math
import time
from pathlib import Path

import numpy as np

PAPER_PROPOSED = {"x1e": 0.5014, "x2e": 0.0871, "x3e": 0.4871}


UNFINISHED = ("unfinished: the process stopped before the run ended (killed?); the files hold "
              "the rows up to last_time")


class ResultWriter:
    """Write rows to DIR/results.csv as they come, whole rows only, at least every
    flush_every_s, and keep the error columns for the RMSE.  metrics.json is written at each
    flush too, saying the run is unfinished, so a killed run leaves both files readable."""

    def __init__(self, out_dir, columns, error_columns, info=None, flush_every_s=0.5):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.columns = list(columns)
        self.info = dict(info or {})
        self._err_idx = [self.columns.index(c) for c in error_columns]
        self._sq = np.zeros(len(error_columns))
        self.rows = 0
        self.last_time = None
        self._pending = []      # formatted rows not yet on disk
        self._file = open(self.dir / "results.csv", "w", newline="")
        csv.writer(self._file).writerow(["time"] + self.columns)
        self._flush_every = flush_every_s
        self.flush()

    def append(self, t, values):
        self._pending.append(",".join([repr(float(t))] + [repr(float(v)) for v in values]))
        errs = np.asarray([values[i] for i in self._err_idx], float)
        self._sq += errs * errs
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
        if not self.rows or not self._err_idx:
            return {"x1e": math.nan, "x2e": math.nan, "x3e": math.nan}
        r = np.sqrt(self._sq / self.rows)
        return {"x1e": float(r[0]), "x2e": float(r[1]), "x3e": float(r[2])}

    def close(self, metrics):
        """Write the last rows, close results.csv and write the final metrics.json (info,
        metrics, rmse, rows, end time)."""
        self.flush()
        self._file.close()
        return self._write_metrics({**self.info, **metrics})

    def _write_metrics(self, metrics):
        full = dict(metrics)
        full.setdefault("rmse", self.rmse())
        full["rows"] = self.rows
        full["last_time"] = self.last_time
        full["paper_rmse"] = PAPER_PROPOSED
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


def rmse_table(rmse, paper_rows):
    """Our RMSE beside the paper's Table 2, as text."""
    lines = [f"{'controller':28s} {'x1e':>8s} {'x2e':>8s} {'x3e':>8s}"]
    for name, vals in paper_rows.items():
        lines.append(f"{'paper: ' + name:28s} " + " ".join(f"{v:8.4f}" for v in vals[:3]))
    lines.append(f"{'this run':28s} " + " ".join(
        f"{rmse[k]:8.4f}" if rmse[k] is not None and math.isfinite(rmse[k]) else f"{'nan':>8s}"
        for k in ("x1e", "x2e", "x3e")))
    return "\n".join(lines)
