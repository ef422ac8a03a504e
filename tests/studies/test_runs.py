"""harness/studies/runs.py: one co-simulation of a project controller on the paper's system,
as a job for a process pool (what the comparison and the tuning run case by case).  Short
runs on the session's FMUs, in this process."""
import os

import pytest

from harness.studies import runs
from harness.studies.cluster import FMU_FOLDER_VARIABLE


@pytest.fixture
def on_dist(dist, monkeypatch):
    """run_case on the session's FMUs instead of dist/."""
    monkeypatch.setenv(FMU_FOLDER_VARIABLE, str(dist))
    return dist


def test_a_case_gives_the_summary_and_every_tenth_point(on_dist):
    row = runs.run_case(runs.case("SMCController", "paper", {}, 0.05, "jacobi", True).params)
    assert (row["controller"], row["case"], row["master"], row["ended"]) == (
        "SMCController", "paper", "jacobi", "completed")
    assert set(row["rmse"]) == {"x1e", "x2e", "x3e"}
    assert row["tracks"] is (row["late_max_abs_e"] < runs.BOUND)
    assert row["wall_s"] > 0 and row["controller_step_us"] > 0
    assert len(row["peak_u"]) == 2 and all(u > 0 for u in row["peak_u"])
    trajectory = row["trajectory"]
    assert trajectory["time"] == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
    assert len(trajectory["e"]) == 3 and all(len(e) == 6 for e in trajectory["e"])
    assert "trajectory" not in runs.run_case(
        runs.case("SMCController", "paper", {}, 0.01, "jacobi").params)


def test_a_case_that_fails_is_a_row_that_does_not_track(on_dist):
    row = runs.run_case(runs.case("T3Controller", "bad k", {("controller", "k"): -1.0},
                                   0.01).params)
    assert row["ended"].startswith("error: FMU controller: fmi2DoStep returned discard")
    assert row["tracks"] is False and "rmse" not in row


def test_the_pool_spawns_fresh_processes():
    with runs.pool(1) as one:
        assert one._mp_context.get_start_method() == "spawn"
        assert one.submit(os.getpid).result() != os.getpid()
