"""harness/studies/robot.py: the robot study's cases, one co-simulated case, the tuning's
winner and the table, on rows made here."""
import math

import pytest

from harness.studies import robot


def test_the_cases_cover_every_trajectory_condition_and_step_once():
    cases = list(robot.cases())
    assert len(cases) == len(set(cases))
    told = [c for c in cases if c[2].endswith("told")]
    assert {c[0] for c in told} == {"T3UnicycleController"}        # Kanayama has no limits
    per_controller = len(robot.SHAPES) * len(robot.STEPS)
    assert len(cases) == per_controller * (2 * len(robot.CONDITIONS) - 1)
    assert robot.CONDITIONS["wheel limit, told"]["controller.max_speed"] == \
        pytest.approx(0.05 * robot.WHEEL_LIMIT)


def test_the_grid_ties_kanayama_s_heading_gain_to_its_cross_track_gain():
    grid = list(robot.grid("KanayamaController"))
    assert len(grid) == 9
    assert all(g["theta_gain"] == pytest.approx(2 * math.sqrt(g["y_gain"])) for g in grid)
    assert {g["x_gain"] for g in grid} == {4.0, 10.0, 25.0}
    assert len(list(robot.grid("T3UnicycleController"))) == 9


def test_one_case_is_co_simulated_and_measured(dist):
    row = robot.run_case(robot.Case("KanayamaController", "circle",
                                    {"plant.max_wheel_speed": 14.0}, 0.01, 11.0))
    assert row["ended"] == "completed", row
    assert row["late_max_position_error"] < 0.01
    assert 0.0 < row["wheels_at_limit"] < 0.5        # the limit binds in the transient only
    assert row["controller_step_us"] > 0


def tuning_row(controller, gains, position, rmse, ended="completed"):
    return {"controller": controller, "gains": gains, "ended": ended,
            "late_max_position_error": position, "rmse_position": rmse, "rmse_heading": rmse}


def test_the_winner_is_the_admissible_candidate_of_the_least_summed_rmse():
    a, b, c = {"x_gain": 1.0}, {"x_gain": 2.0}, {"x_gain": 3.0}
    rows = [tuning_row("K", a, 0.01, 0.1), tuning_row("K", a, 0.01, 0.1),
            tuning_row("K", b, 0.01, 0.05), tuning_row("K", b, 0.2, 0.01),   # b not admissible
            tuning_row("K", c, 0.01, 0.09), tuning_row("K", c, 0.01, 0.09)]
    best = robot.winners(rows)
    assert best["K"][0] == c and best["K"][1] == pytest.approx(4 * 0.09)
    assert robot.defaults_are_winners(best, {"K": {"x_gain": 3.0}}) == {"K": True}
    assert robot.defaults_are_winners(best, {"K": {"x_gain": 1.0}, "L": {}}) == \
        {"K": False, "L": False}


def test_the_table_has_a_row_per_trajectory_and_condition_that_ran():
    rows = [{"controller": "T3UnicycleController", "shape": "lane", "condition": "nominal",
             "step": 0.01, "ended": "completed", "late_max_position_error": 1.5e-5,
             "late_max_heading_error": 2.9e-5, "peak_omega": 13.3},
            {"controller": "KanayamaController", "shape": "lane", "condition": "nominal",
             "step": 0.01, "ended": "error: x"}]
    lines = robot.table(rows, 0.01).splitlines()
    assert len(lines) == 3
    assert lines[2] == "| lane | nominal | 1.5e-05 | 2.9e-05 | 13.3 | failed |  |  |"
