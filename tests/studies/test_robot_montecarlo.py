"""harness/studies/robot_montecarlo.py: the robot's Monte Carlo draws, its cases, two short
cases co-simulated here with the session's FMUs, its summary, and the command
`t3nwr montecarlo --robot` end to end on a local cluster of two."""
import dataclasses
import json
import os
import subprocess

import numpy as np
import pyarrow.parquet as pq
import pytest

from conftest import harness_command
from harness.studies import robot_montecarlo, success_rates
from harness.studies.cluster import FMU_FOLDER_VARIABLE

ROBOT_CONTROLLERS = ["T3UnicycleController", "KanayamaController"]
# the documented ranges (uniform) of each drawn value
RANGES = {"slip": (0.0, 0.1), "skid_amplitude": (0.0, 0.05), "skid_frequency": (0.5, 2.0),
          "max_wheel_speed": (14.0, 40.0), "motor_time_constant": (0.0, 0.05),
          "dx": (-0.5, 0.5), "dy": (-0.5, 0.5), "dtheta": (-0.5, 0.5)}


def test_the_draws_follow_the_documented_distributions():
    draws = [robot_montecarlo.draw(s) for s in np.random.SeedSequence(7).spawn(400)]
    for name, (low, high) in RANGES.items():
        values = np.array([getattr(d, name) for d in draws])
        assert low <= values.min() and values.max() <= high, name
        # 400 uniform draws cover most of their range: neither end is far from a draw
        assert values.min() < low + 0.05 * (high - low), name
        assert values.max() > high - 0.05 * (high - low), name
    shapes = [d.shape for d in draws]
    assert {s: shapes.count(s) for s in robot_montecarlo.SHAPES} == pytest.approx(
        {s: 400 / 3 for s in robot_montecarlo.SHAPES}, abs=40)


def test_a_draw_depends_on_its_seed_alone():
    assert robot_montecarlo.draw(5) == robot_montecarlo.draw(5) != robot_montecarlo.draw(6)
    first = robot_montecarlo.cases(3, 11, ROBOT_CONTROLLERS)
    assert [c.params for c in first] == [c.params for c in
                                         robot_montecarlo.cases(3, 11, ROBOT_CONTROLLERS)]
    # more samples keep the first ones (each sample has its own child of the seed)
    more = robot_montecarlo.cases(5, 11, ROBOT_CONTROLLERS)
    assert [c.params for c in more[:len(first)]] == [c.params for c in first]
    other = robot_montecarlo.cases(3, 12, ROBOT_CONTROLLERS)
    assert [c.params["draw"] for c in other] != [c.params["draw"] for c in first]


def test_every_controller_runs_on_the_same_draws():
    cases = robot_montecarlo.cases(4, 3, ROBOT_CONTROLLERS, stop=5.0)
    assert [c.key for c in cases] == [f"{name}/{i}" for i in range(4)
                                      for name in ROBOT_CONTROLLERS]
    for i in range(4):
        t3, kanayama = (c.params for c in cases if c.params["sample"] == i)
        assert {k: v for k, v in t3.items() if k != "controller"} == \
            {k: v for k, v in kanayama.items() if k != "controller"}
        assert t3["stop"] == 5.0 and t3["step"] == 0.01
    json.dumps([c.params for c in cases])       # what the workers are sent: plain JSON


def test_the_offset_is_added_to_the_config_s_start():
    d = robot_montecarlo.draw(2)
    config = robot_montecarlo.config_start("lane")
    assert config == {"x_start": pytest.approx(0.11239816506084378),
                      "y_start": pytest.approx(0.34258816747073345),
                      "theta_start": pytest.approx(0.8657737500283538)}
    settings = dataclasses.replace(d, shape="lane").plant_settings(config)
    assert settings["x_start"] == pytest.approx(config["x_start"] + d.dx)
    assert settings["y_start"] == pytest.approx(config["y_start"] + d.dy)
    assert settings["theta_start"] == pytest.approx(config["theta_start"] + d.dtheta)
    assert settings["max_wheel_speed"] == d.max_wheel_speed and settings["slip"] == d.slip
    case = robot_montecarlo.cases(1, 0, ["KanayamaController"])[0]
    start = robot_montecarlo.config_start(case.params["shape"])
    x_start = {k: v for _, k, v in case.params["settings"]}["x_start"]
    assert x_start == pytest.approx(start["x_start"] + case.params["draw"]["dx"])
    assert case.params["stop"] == robot_montecarlo.STOP == 40.0


def a_case(controller, shape, **drawn):
    """A case of `controller` on `shape` with the given draw (the rest nominal), 6 s."""
    d = robot_montecarlo.Draw(**{"shape": shape, "slip": 0.0, "skid_amplitude": 0.0,
                                 "skid_frequency": 1.0, "max_wheel_speed": 40.0,
                                 "motor_time_constant": 0.0, "dx": 0.0, "dy": 0.0,
                                 "dtheta": 0.0, **drawn})
    settings = d.plant_settings(robot_montecarlo.config_start(shape))
    return {"controller": controller, "sample": 0, "shape": shape, "draw": dataclasses.asdict(d),
            "settings": [["plant", k, v] for k, v in settings.items()], "stop": 6.0,
            "step": 0.01}


@pytest.mark.slow
def test_two_short_cases_run_and_are_measured(dist, monkeypatch):
    monkeypatch.setenv(FMU_FOLDER_VARIABLE, str(dist))
    nominal = robot_montecarlo.run_sample(a_case("KanayamaController", "circle"))
    assert nominal["ended"] == "completed", nominal
    assert nominal["t_late"] == 3.0                 # a 6 s run's late window: from stop / 2
    assert nominal["success"] and nominal["late_max_position_error"] < robot_montecarlo.BOUND
    assert nominal["rmse_position"] > nominal["late_max_position_error"]   # the start's offset
    assert nominal["wall_s"] > 0
    # the hardest draw: 0.9 m and 0.7 rad off, wheels at 14 rad/s, slip and lag at their most
    hard = robot_montecarlo.run_sample(a_case("T3UnicycleController", "lane", dx=-0.5,
                                              dy=0.5, dtheta=0.5, max_wheel_speed=14.0,
                                              slip=0.1, motor_time_constant=0.05))
    assert hard["ended"] == "completed", hard
    assert hard["wheels_at_limit"] > 0
    assert hard["success"] == (hard["late_max_position_error"] < robot_montecarlo.BOUND)
    assert hard["rmse_position"] > nominal["rmse_position"]


def logged(controller, shape, status="ok", **result):
    return {"key": f"{controller}/{shape}", "status": status, "message": "",
            "params": {"controller": controller, "shape": shape}, "result": result}


def test_the_summary_counts_successes_quantiles_and_trajectories():
    completed = {"ended": "completed", "late_max_heading_error": 0.1, "rmse_heading": 0.2}
    rows = [logged("K", "circle", success=True, late_max_position_error=0.01,
                   rmse_position=0.1, **completed),
            logged("K", "lane", success=False, late_max_position_error=0.5,
                   rmse_position=0.3, **completed),
            logged("K", "lane", success=False, ended="error: the FMU said no"),
            logged("K", "figure8", status="crashed")]
    summary = robot_montecarlo.summarise(rows, ["K"])["K"]
    assert summary["cases"] == 4 and summary["successes"] == 1
    assert summary["success_rate"] == 0.25
    assert summary["success_rate_95"] == pytest.approx(list(success_rates.wilson(1, 4)))
    assert summary["late_max_position_error_quantiles"]["0.5"] == pytest.approx(0.255)
    assert summary["rmse_position_quantiles"]["0.05"] == pytest.approx(0.11)
    assert set(summary["late_max_heading_error_quantiles"]) == {"0.05", "0.5", "0.95"}
    assert (summary["crashed"], summary["failed"], summary["run_errors"]) == (1, 0, 1)
    assert summary["by_shape"] == {"circle": {"cases": 1, "successes": 1},
                                   "figure8": {"cases": 1, "successes": 0},
                                   "lane": {"cases": 2, "successes": 0}}
    table = robot_montecarlo.table({"K": summary})
    assert "| K | 1 of 4 | 0.05 to 0.70 | 0.255 | 0.2 | 1 / 0 |" in table


@pytest.mark.slow
def test_the_command_runs_the_robot_study_on_a_local_cluster(tmp_path, dist):
    out = tmp_path / "robotmc"
    r = subprocess.run(harness_command("montecarlo", "--robot", "--samples", "1", "--stop", "3",
                                       "--workers", "2", "--no-progress", "--out", out),
                       capture_output=True, text=True, timeout=600,
                       env={**os.environ, FMU_FOLDER_VARIABLE: str(dist)})
    assert r.returncode == 0, r.stdout + r.stderr
    written = json.loads((out / "summary.json").read_text())
    assert written["settings"] == {"robot": True, "samples": 1, "seed": 0, "stop": 3.0,
                                   "step": 0.01, "bound": 0.1}
    assert set(written["controllers"]) == set(ROBOT_CONTROLLERS)
    for name, summary in written["controllers"].items():
        assert set(summary) == {
            "cases", "successes", "success_rate", "success_rate_95",
            "late_max_position_error_quantiles", "rmse_position_quantiles",
            "late_max_heading_error_quantiles", "rmse_heading_quantiles", "crashed",
            "failed", "run_errors", "by_shape"}, name
        assert summary["cases"] == 1 and summary["crashed"] == summary["failed"] == 0
        low, high = summary["success_rate_95"]
        assert low <= summary["success_rate"] <= high
        assert summary["late_max_position_error_quantiles"]["0.5"] > 0
    table = pq.read_table(out / "cases.parquet").to_pydict()
    assert sorted(table["key"]) == [f"{name}/0" for name in sorted(ROBOT_CONTROLLERS)]
    assert set(table["status"]) == {"ok"}
    assert len(set(table["param.shape"])) == 1          # both on the one sample's trajectory
    assert (out / "montecarlo_ecdf.png").stat().st_size > 10_000
    assert "| T3UnicycleController | " in r.stdout
