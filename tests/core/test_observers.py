"""harness/core/observers.py: the result files of a run (docs/interface.md, "Result files"):
results.csv streamed in whole rows, metrics.json with the RMSE of the true and measured
tracking errors and how the run ended, written at every flush and at the end; the progress
bar.  The observers are driven here as harness.run drives them."""
import csv
import io
import json
import math

import numpy as np
import pytest

from harness.core.observers import UNFINISHED, CsvWriter, LiveMetrics, ProgressBar
from harness.core.result import Result, RowBuffer, RunStart
from harness.core.system import System
from harness.core.tracking import Tracked

COLUMNS = ("plant.x1", "controller.x1d", "controller.e1", "controller.u1")
TRACKING = [Tracked("x1e", "plant.x1", "controller.x1d", "controller.e1")]
ROWS = [(0.0, [2.5, 2.0, 0.5, 3.0]), (0.001, [2.4, 2.1, 0.25, 2.9]),
        (0.002, [2.2, 2.2, -0.125, 2.8])]


def start(tracking=TRACKING, columns=COLUMNS, steps=2):
    system = System({"plant": "p.fmu", "controller": "c.fmu"}, [], ["controller", "plant"],
                    tracking=list(tracking))
    return RunStart(system, "master", "gauss-seidel", tuple(columns), steps * 1e-3, 1e-3, steps,
                    RowBuffer(columns, capacity=1))


def result_of(begun, rows, ended="completed", wall_s=0.5):
    data = np.array([[t, *v] for t, v in rows]) if rows else np.empty((0, 1 + len(begun.columns)))
    return Result(data[:, 0], {c: data[:, i + 1] for i, c in enumerate(begun.columns)}, ended,
                  begun, wall_s)


def metrics(folder):
    return json.loads((folder / "metrics.json").read_text())


def rows_of(folder):
    with open(folder / "results.csv", newline="") as fh:
        return list(csv.reader(fh))


def files(folder, info=None, flush_every_s=1e9):
    live = LiveMetrics(folder, info)
    return [CsvWriter(folder, flush_every_s, on_flush=live.flushed), live]


def drive(observers, begun, rows, ended="completed", wall_s=0.5):
    for o in observers:
        o.started(begun)
    for t, values in rows:
        begun.recorded.append(t, values)        # as harness.run does, before the observers
        for o in observers:
            o.observed(t, values)
    result = result_of(begun, rows, ended, wall_s)
    for o in observers:
        o.finished(result)
    return result


def test_results_csv_has_the_header_and_whole_rows_as_they_come(tmp_path):
    writer = CsvWriter(tmp_path / "out", flush_every_s=0.0)
    writer.started(start())
    assert rows_of(tmp_path / "out") == [["time", *COLUMNS]]
    for t, values in ROWS:
        writer.observed(t, values)
    text = (tmp_path / "out" / "results.csv").read_bytes()
    assert text.endswith(b"\r\n") and text.count(b"\r\n") == 4
    body = rows_of(tmp_path / "out")[1:]
    assert body[1] == ["0.001", "2.4", "2.1", "0.25", "2.9"]      # repr: reads back the same
    assert [float(r[0]) for r in body] == [0.0, 0.001, 0.002]
    writer.finished(result_of(start(), ROWS))


def test_rows_wait_in_memory_until_a_flush_and_metrics_follow_the_flush(tmp_path):
    writer, live = files(tmp_path)
    begun = start()
    writer.started(begun)
    live.started(begun)
    begun.recorded.append(*ROWS[0])
    writer.observed(*ROWS[0])
    live.observed(*ROWS[0])
    assert len(rows_of(tmp_path)) == 1 and metrics(tmp_path)["rows"] == 0
    writer.flush()
    assert len(rows_of(tmp_path)) == 2 and metrics(tmp_path)["rows"] == 1
    assert metrics(tmp_path)["last_time"] == 0.0


def test_metrics_say_unfinished_until_the_end(tmp_path):
    writer, live = files(tmp_path, {"engine": "master", "step": 1e-3})
    begun = start()
    writer.started(begun)
    live.started(begun)
    m = metrics(tmp_path)
    assert m["ended"] == UNFINISHED and m["ended"].startswith("unfinished")
    assert (m["engine"], m["rows"], m["last_time"]) == ("master", 0, None)
    assert m["rmse"] == {"x1e": None}                   # NaN before any row: null
    for t, values in ROWS[:2]:
        begun.recorded.append(t, values)
        writer.observed(t, values)
        live.observed(t, values)
    writer.flush()
    m = metrics(tmp_path)
    assert m["ended"] == UNFINISHED and (m["rows"], m["last_time"]) == (2, 0.001)
    begun.recorded.append(*ROWS[2])
    writer.observed(*ROWS[2])
    live.observed(*ROWS[2])
    result = result_of(begun, ROWS)
    writer.finished(result)
    live.finished(result)
    m = metrics(tmp_path)
    assert m == json.loads(json.dumps(live.metrics))
    assert set(m) == {"engine", "step", "master", "ended", "wall_s", "rmse", "tracking",
                      "rmse_measured", "rows", "last_time", "steps"}
    assert (m["ended"], m["rows"], m["last_time"], m["steps"]) == ("completed", 3, 0.002, 2)
    assert m["tracking"] == {"x1e": {"actual": "plant.x1", "reference": "controller.x1d",
                                     "measured": "controller.e1"}}
    # the true error is plant minus reference, the measured one the controller's e1
    assert m["rmse"]["x1e"] == pytest.approx(math.sqrt((0.25 + 0.09 + 0.0) / 3), rel=1e-12)
    assert m["rmse_measured"]["x1e"] == pytest.approx(
        math.sqrt((0.25 + 0.0625 + 0.015625) / 3), rel=1e-12)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json", "results.csv"]


def test_no_rmse_measured_without_a_measured_column(tmp_path):
    observers = files(tmp_path)
    drive(observers, start([Tracked("x1e", "plant.x1", "controller.x1d")]), ROWS[:1])
    m = metrics(tmp_path)
    assert "rmse_measured" not in m
    assert m["tracking"] == {"x1e": {"actual": "plant.x1", "reference": "controller.x1d"}}


def test_no_tracking_gives_empty_figures(tmp_path):
    drive(files(tmp_path), start([], ["plant.x1"], steps=1), [(0.0, [1.0])])
    m = metrics(tmp_path)
    assert (m["rmse"], m["tracking"], m["rows"]) == ({}, {}, 1)


def test_nan_and_inf_are_written_as_null(tmp_path):
    drive(files(tmp_path, {"note": math.nan}), start(), [(0.0, [math.inf, 0.0, math.nan, 1.0])],
          "error: diverged", math.inf)
    m = metrics(tmp_path)
    assert (m["rmse"], m["rmse_measured"], m["note"], m["wall_s"]) == (
        {"x1e": None}, {"x1e": None}, None, None)
    assert "NaN" not in (tmp_path / "metrics.json").read_text()
    assert rows_of(tmp_path)[1] == ["0.0", "inf", "0.0", "nan", "1.0"]
    assert m["ended"] == "error: diverged"


def test_the_progress_bar_ends_at_100_percent_and_a_line_break():
    stream = io.StringIO()
    bar = ProgressBar(True, stream)
    drive([bar], start(), ROWS)
    text = stream.getvalue()
    assert text.endswith("100.0 %  t =   0.002 s\n")
    quiet = io.StringIO()
    drive([ProgressBar(False, quiet)], start(), ROWS)
    assert quiet.getvalue() == ""


def test_the_row_buffer_grows_and_keeps_every_row():
    buffer = RowBuffer(["a", "b"], capacity=1)
    for k in range(1000):
        buffer.append(k * 0.5, [k, -k])
    time, columns = buffer.arrays()
    assert buffer.rows == 1000 and time[-1] == 499.5
    assert columns["a"].tolist() == list(range(1000)) and columns["b"][999] == -999
    time, columns = buffer.arrays(3)
    assert time.tolist() == [0.0, 0.5, 1.0] and columns["b"].tolist() == [0, -1, -2]
