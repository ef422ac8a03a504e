"""harness/studies/compare.py: the paper's Table 2 and the harder cases as tables and files,
on synthetic rows (the command's short run of every controller: tests/test_compare_cli.py)."""
import csv
import json

import pytest

from harness.studies import compare
from t3nwr.paper import TABLE2


def paper_row(controller, wall=1.5):
    return {"controller": controller, "case": "paper", "master": "gauss-seidel",
            "ended": "completed", "rmse": {"x1e": 0.9, "x2e": 0.4, "x3e": 0.05},
            "late_max_abs_e": 0.012, "tracks": True, "wall_s": wall, "controller_step_us": 41.7,
            "peak_u": [5.0, 6.0],
            "trajectory": {"time": [0.0, 0.01, 0.02], "e": [[0.5, 0.4, 0.3]] * 3}}


FAILED = {"controller": "MPCController", "case": "disturbance x2", "master": "gauss-seidel",
          "ended": "error: FMU controller: fmi2DoStep returned discard", "tracks": False}


def test_the_paper_table_puts_each_controller_beside_its_paper_row():
    lines = compare.paper_table([paper_row("T3Controller"), paper_row("NewController"),
                                 {**FAILED, "case": "paper"}]).splitlines()
    assert len(lines) == 5 and lines[1] == "|" + " --- |" * 11
    cells = [c.strip() for c in lines[2].split("|")[1:-1]]
    assert cells[:7] == ["T3Controller", "0.9000", "0.4000", "0.0500", "1.50", "42", "0.012"]
    assert cells[7:] == [str(v) for v in TABLE2[compare.PAPER_ROW["T3Controller"]]]
    assert [c.strip() for c in lines[3].split("|")[8:-1]] == [""] * 4    # no paper row
    assert lines[4].startswith("| MPCController | error: FMU controller")


def test_the_cases_table_says_which_track():
    rows = [{**paper_row("SMCController"), "case": "disturbance x2"},
            {**paper_row("T3Controller"), "case": "f linear", "tracks": False}, FAILED]
    lines = compare.cases_table(rows).splitlines()
    assert lines[2].endswith("| 0.012 | yes |") and lines[3].endswith("| **no** |")
    assert lines[4] == ("| disturbance x2 | MPCController | | | | | no: error: FMU controller: "
                        "fmi2DoStep returned discard |")


def test_every_case_sets_the_plant_or_the_controller():
    assert len(compare.CASES) == 5
    assert all(fmu in ("plant", "controller") for settings in compare.CASES.values()
               for fmu, _ in settings)
    assert set(compare.PAPER_ROW.values()) <= set(TABLE2)


def test_write_gives_json_csv_and_the_error_plot(tmp_path):
    rows = [paper_row("T3Controller"), paper_row("SMCController", wall=2.0)]
    cases = [FAILED]
    paths = compare.write(rows, cases, tmp_path / "out", "jacobi", 2.0, 1)
    assert [p.name for p in paths] == ["compare.json", "compare.csv", "compare_errors.png"]
    summary = json.loads(paths[0].read_text())
    assert (summary["master"], summary["stop"], summary["repeats"], summary["step"]) == (
        "jacobi", 2.0, 1, 1e-3)
    assert all("trajectory" not in r for r in summary["paper"])
    assert summary["paper"][1]["wall_s"] == 2.0 and summary["cases"] == cases
    with open(paths[1]) as fh:
        table = list(csv.reader(fh))
    assert table[0] == ["case", "controller", "x1e", "x2e", "x3e", "late_max_abs_e", "tracks",
                        "wall_s", "controller_step_us", "ended"]
    assert table[1][:3] == ["paper", "T3Controller", "0.9"] and table[1][7] == "1.5"
    assert table[3][:2] == ["disturbance x2", "MPCController"] and table[3][7:9] == ["", ""]
    assert paths[2].stat().st_size > 10_000


class Inline:
    """The pool of fresh processes, run in this process instead."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def submit(self, fn, job):
        result = fn(job)
        return type("Done", (), {"result": lambda self: result})()


def test_run_paper_takes_the_medians_of_the_timings(monkeypatch):
    timings = iter([3.0, 1.0, 2.0])

    def fake_run_case(params):
        return {**paper_row(params["controller"], wall=next(timings)), "keep": params["keep"]}

    monkeypatch.setattr(compare, "run_case", fake_run_case)
    monkeypatch.setattr(compare, "pool", lambda workers: Inline())
    (row,) = compare.run_paper(["T3Controller"], 2.0, "jacobi", 3)
    assert row["keep"] is True                   # the first run keeps its trajectory
    assert row["wall_s_runs"] == [3.0, 1.0, 2.0] and row["wall_s"] == pytest.approx(2.0)


def test_on_another_engine_the_paper_case_has_no_step_time_and_says_its_engine(monkeypatch,
                                                                              tmp_path):
    """libcosim, ecos and the reference engine do not time the FMUs' steps: the median is
    None and the table prints '-'; the cases carry the engine to their worker."""
    seen = []

    def fake_run_case(params):
        seen.append(params)
        return {**paper_row(params["controller"]), "controller_step_us": None,
                "engine": params["engine"]}

    monkeypatch.setattr(compare, "run_case", fake_run_case)
    monkeypatch.setattr(compare, "pool", lambda workers: Inline())
    (row,) = compare.run_paper(["T3Controller"], 2.0, "gauss-seidel", 2, "libcosim")
    assert [p["engine"] for p in seen] == ["libcosim", "libcosim"]
    assert row["controller_step_us"] is None and row["engine"] == "libcosim"
    cells = [c.strip() for c in compare.paper_table([row]).splitlines()[2].split("|")[1:-1]]
    assert cells[5] == "-"
    compare.write([row], [], tmp_path, "gauss-seidel", 2.0, 2, "libcosim")
    assert json.loads((tmp_path / "compare.json").read_text())["engine"] == "libcosim"
