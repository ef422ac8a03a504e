"""harness/core/recorder.py: the result files of a run (docs/interface.md, "Result files"):
results.csv streamed in whole rows, metrics.json with the RMSE of the true and measured
tracking errors and how the run ended, written at every flush and at the close."""
import csv
import json
import math

import pytest

from harness.core.errors import CosimError
from harness.core.recorder import UNFINISHED, ResultWriter, rmse_table
from harness.core.tracking import Tracked

COLUMNS = ["plant.x1", "controller.x1d", "controller.e1", "controller.u1"]
TRACKING = [Tracked("x1e", "plant.x1", "controller.x1d", "controller.e1")]
ROWS = [(0.0, [2.5, 2.0, 0.5, 3.0]), (0.001, [2.4, 2.1, 0.25, 2.9]),
        (0.002, [2.2, 2.2, -0.125, 2.8])]


def metrics(folder):
    return json.loads((folder / "metrics.json").read_text())


def rows_of(folder):
    with open(folder / "results.csv", newline="") as fh:
        return list(csv.reader(fh))


def test_results_csv_has_the_header_and_whole_rows_as_they_come(tmp_path):
    writer = ResultWriter(tmp_path / "out", COLUMNS, TRACKING, flush_every_s=0.0)
    assert rows_of(tmp_path / "out") == [["time"] + COLUMNS]
    for t, values in ROWS:
        writer.append(t, values)
    text = (tmp_path / "out" / "results.csv").read_bytes()
    assert text.endswith(b"\r\n") and text.count(b"\r\n") == 4
    body = rows_of(tmp_path / "out")[1:]
    assert body[1] == ["0.001", "2.4", "2.1", "0.25", "2.9"]      # repr: reads back the same
    assert [float(r[0]) for r in body] == [0.0, 0.001, 0.002]
    writer.close({"ended": "completed"})


def test_rows_wait_in_memory_until_a_flush(tmp_path):
    writer = ResultWriter(tmp_path, COLUMNS, TRACKING, flush_every_s=1e9)
    writer.append(*ROWS[0])
    assert len(rows_of(tmp_path)) == 1 and metrics(tmp_path)["rows"] == 0
    writer.flush()
    assert len(rows_of(tmp_path)) == 2 and metrics(tmp_path)["rows"] == 1
    writer.close({})


def test_metrics_say_unfinished_until_the_close(tmp_path):
    writer = ResultWriter(tmp_path, COLUMNS, TRACKING, info={"engine": "fmpy", "step": 1e-3},
                          flush_every_s=1e9)
    m = metrics(tmp_path)
    assert m["ended"] == UNFINISHED and m["ended"].startswith("unfinished")
    assert (m["engine"], m["rows"], m["last_time"]) == ("fmpy", 0, None)
    assert m["rmse"] == {"x1e": None}                   # NaN before any row: null
    for t, values in ROWS[:2]:
        writer.append(t, values)
    writer.flush()
    m = metrics(tmp_path)
    assert m["ended"] == UNFINISHED and (m["rows"], m["last_time"]) == (2, 0.001)
    writer.append(*ROWS[2])
    final = writer.close({"ended": "completed", "wall_s": 0.5})
    m = metrics(tmp_path)
    assert m == final
    assert set(m) == {"engine", "step", "ended", "wall_s", "rmse", "tracking", "rmse_measured",
                      "rows", "last_time"}
    assert (m["ended"], m["rows"], m["last_time"]) == ("completed", 3, 0.002)
    assert m["tracking"] == {"x1e": {"actual": "plant.x1", "reference": "controller.x1d",
                                     "measured": "controller.e1"}}
    # the true error is plant minus reference, the measured one the controller's e1
    assert m["rmse"]["x1e"] == pytest.approx(math.sqrt((0.25 + 0.09 + 0.0) / 3), rel=1e-12)
    assert m["rmse_measured"]["x1e"] == pytest.approx(
        math.sqrt((0.25 + 0.0625 + 0.015625) / 3), rel=1e-12)
    assert writer.rmse() == m["rmse"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json", "results.csv"]


def test_no_rmse_measured_without_a_measured_column(tmp_path):
    writer = ResultWriter(tmp_path, COLUMNS, [Tracked("x1e", "plant.x1", "controller.x1d")])
    writer.append(*ROWS[0])
    m = writer.close({"ended": "completed"})
    assert "rmse_measured" not in m and "rmse_measured" not in metrics(tmp_path)
    assert m["tracking"] == {"x1e": {"actual": "plant.x1", "reference": "controller.x1d"}}


def test_no_tracking_gives_empty_figures(tmp_path):
    writer = ResultWriter(tmp_path, ["plant.x1"], [])
    writer.append(0.0, [1.0])
    m = writer.close({"ended": "completed"})
    assert (m["rmse"], m["tracking"], m["rows"]) == ({}, {}, 1)


def test_a_tracked_column_not_among_the_columns_is_refused(tmp_path):
    tracking = [Tracked("x1e", "plant.x1", "controller.x1d", "controller.e9")]
    with pytest.raises(CosimError, match="the tracked column controller.e9 is not an output of "
                                         "the system; its outputs are plant.x1, controller.x1d"):
        ResultWriter(tmp_path / "out", COLUMNS, tracking)
    assert not (tmp_path / "out").exists()               # refused before any file


def test_nan_and_inf_are_written_as_null(tmp_path):
    writer = ResultWriter(tmp_path, COLUMNS, TRACKING, info={"note": math.nan})
    writer.append(0.0, [math.inf, 0.0, math.nan, 1.0])
    final = writer.close({"ended": "error: diverged", "wall_s": math.inf})
    assert final["rmse"]["x1e"] == math.inf and math.isnan(final["rmse_measured"]["x1e"])
    m = metrics(tmp_path)
    assert (m["rmse"], m["rmse_measured"], m["note"], m["wall_s"]) == (
        {"x1e": None}, {"x1e": None}, None, None)
    assert "NaN" not in (tmp_path / "metrics.json").read_text()
    assert rows_of(tmp_path)[1] == ["0.0", "inf", "0.0", "nan", "1.0"]


def test_rmse_table_puts_the_run_beside_the_reference_rows():
    text = rmse_table({"x1e": 0.5, "x2e": math.nan, "x3e": None},
                      {"paper: proposed": (1.0154, 0.5014, 0.25, 12.0)})
    lines = text.splitlines()
    assert lines[0].split() == ["controller", "x1e", "x2e", "x3e"]
    assert lines[1].split() == ["paper:", "proposed", "1.0154", "0.5014", "0.2500"]
    assert lines[2].split() == ["this", "run", "0.5000", "nan", "nan"]
