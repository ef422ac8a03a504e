"""harness/studies/robustness.py: the loop with the Sensor and Actuator FMUs
(harness/configs/sensor_actuator.toml), the controller under noise, saturation and delay at
1 ms steps, and the grid's pieces (conditions, saturation limits, table, files).  The two FMUs
by hand: tests/fmus/test_sensor_actuator_fmus.py."""
import csv
import json
import math

import numpy as np
import pytest

from harness.core.config import load_config
from harness.core.errors import CosimError
from harness.engines.master import simulate_system
from harness.core.tracking import true_errors
from harness.studies import robustness
from harness.studies.robustness import CONFIG
from t3nwr.simulate import simulate


@pytest.fixture(scope="module")
def system(dist):
    return load_config(CONFIG, dist)


def true_late_max(system, t, cols, t_from=10.0):
    return float(np.abs(true_errors(cols, system.tracking)[t >= t_from]).max())


@pytest.mark.slow
def test_noise_and_saturation_keep_the_bound(system):
    """Sensor noise sd 0.01 and actuator saturation at 2.5 times the nominal peak |u|."""
    nominal = simulate(stop=20.0, step=1e-3)
    peak = [float(np.abs(nominal.columns[u]).max()) for u in ("u1", "u2")]
    settings = {("sensor", "noise_std"): 0.01, ("actuator", "u1_limit"): 2.5 * peak[0],
                ("actuator", "u2_limit"): 2.5 * peak[1]}
    t, cols, _ = simulate_system(system, "gauss-seidel", 20.0, 1e-3, settings)
    assert true_late_max(system, t, cols) < 0.1
    assert np.abs(cols["actuator.u2"]).max() <= 2.5 * peak[1]


@pytest.mark.slow
def test_without_the_measurement_filter_noise_breaks_the_bound(system):
    settings = {("sensor", "noise_std"): 0.01, ("controller", "measurement_filter_rate"): 0.0}
    t, cols, _ = simulate_system(system, "gauss-seidel", 12.0, 1e-3, settings)
    assert true_late_max(system, t, cols) > 0.1


@pytest.mark.slow
def test_a_sensor_delay_costs_about_x3d_rate_times_the_delay(system):
    t, cols, _ = simulate_system(system, "gauss-seidel", 12.0, 1e-3, {("sensor", "delay"): 1e-3})
    late = t >= 10.0
    x3d_rate = np.abs(np.gradient(cols["controller.x3d"], t))[late].max()
    assert true_late_max(system, t, cols) == pytest.approx(x3d_rate * 1e-3, rel=0.2)


# ---- the grid's pieces, on synthetic rows --------------------------------------------------

NOMINAL = {"peak_u1": 4.0, "peak_u2": 10.0}


def test_resolve_turns_a_saturation_multiple_into_actuator_limits():
    settings = robustness.CONDITIONS["noise 0.01 + saturation x2.5"]
    assert robustness.resolve(settings, NOMINAL) == {
        ("sensor", "noise_std"): 0.01, ("actuator", "u1_limit"): 10.0,
        ("actuator", "u2_limit"): 25.0}
    assert robustness.resolve(robustness.CONDITIONS["sensor delay 1 ms"], NOMINAL) == {
        ("sensor", "delay"): 1e-3}


def test_every_condition_sets_fmus_of_the_sensor_actuator_system():
    system = load_config(CONFIG)
    assert robustness.CONDITIONS["nominal"] == {}
    for name, settings in robustness.CONDITIONS.items():
        for fmu, _ in robustness.resolve(settings, NOMINAL):
            assert fmu in system.fmus, name
    assert robustness.both("rate_limit", 20.0) == {("actuator", "u1_rate_limit"): 20.0,
                                                   ("actuator", "u2_rate_limit"): 20.0}


def row(condition, late, ended="completed", delay=0.0):
    return {"controller": "T3Controller", "condition": condition, "ended": ended,
            "rmse": {"x1e": 0.1, "x2e": 0.2, "x3e": 0.3}, "late_max_abs_e": late,
            "tracks": late < robustness.BOUND, "peak_u1": 4.0, "peak_u2": 10.0,
            "delay_times_x3d_rate": delay, "wall_s": 1.0}


def test_table_says_which_rows_track():
    rows = [row("nominal", 0.01), row("sensor delay 5 ms", 0.5, delay=0.3),
            {"controller": "T3Controller", "condition": "saturation x0.8", "tracks": False,
             "ended": "error: FMU controller: fmi2DoStep returned discard"}]
    lines = robustness.table(rows).splitlines()
    assert len(lines) == 2 + 3
    assert lines[2].endswith("| yes |") and "0.1000 | 0.2000 | 0.3000" in lines[2]
    assert lines[3].endswith("| **no** |") and "| 0.3 |" in lines[3]
    assert lines[4].endswith("no: error: FMU controller: fmi2DoStep returned discard |")


def test_write_gives_json_csv_and_png(tmp_path):
    rows = [row("nominal", 0.01), row("disturbance x4", 0.02)]
    paths = robustness.write(rows, tmp_path / "out")
    assert [p.name for p in paths] == ["robustness.json", "robustness.csv", "robustness.png"]
    assert json.loads(paths[0].read_text()) == rows
    with open(paths[1]) as fh:
        table = list(csv.reader(fh))
    assert table[0][:3] == ["controller", "condition", "x1e"] and len(table) == 3
    assert table[2][1] == "disturbance x4" and table[2][-2:] == ["True", "completed"]
    assert paths[2].stat().st_size > 10_000


def test_run_case_reports_a_failed_run_as_not_tracking(monkeypatch):
    def failing(*args, **kwargs):
        raise CosimError("FMU plant: fmi2DoStep returned discard at t = 1 s")

    monkeypatch.setattr(robustness, "simulate_system", failing)
    got = robustness.run_case(
        robustness.case("SMCController", "disturbance x4", {}, 20.0).params)
    assert got == {"controller": "SMCController", "condition": "disturbance x4",
                   "ended": "error: FMU plant: fmi2DoStep returned discard at t = 1 s",
                   "tracks": False}


def test_run_case_measures_the_true_error_and_the_peaks(monkeypatch):
    """A synthetic run: the plant 0.05 off the reference after 10 s, actuator peaks 3 and 7."""
    t = np.arange(0, 20001) * 1e-3
    cols = {"plant.x1": np.where(t >= 10, 0.05, 1.0), "controller.x1d": np.zeros_like(t),
            "plant.x2": np.zeros_like(t), "controller.x2d": np.zeros_like(t),
            "plant.x3": 2.0 * t, "controller.x3d": 2.0 * t,
            "controller.e1": np.zeros_like(t), "controller.e2": np.zeros_like(t),
            "controller.e3": np.zeros_like(t),
            "actuator.u1": 3.0 * np.sin(t), "actuator.u2": -7.0 * np.ones_like(t)}
    seen = {}

    def fake(system, master, stop, step, settings):
        seen.update(fmus=dict(system.fmus), master=master, settings=settings)
        return t, cols, 1.5

    monkeypatch.setattr(robustness, "simulate_system", fake)
    got = robustness.run_case(robustness.case("SMCController", "sensor delay 1 ms",
                                              {("sensor", "delay"): 1e-3}, 20.0).params)
    assert seen["fmus"]["controller"].name == "SMCController.fmu"
    assert seen["master"] == "gauss-seidel"
    assert got["ended"] == "completed" and got["late_max_abs_e"] == pytest.approx(0.05)
    assert got["tracks"] is True and got["wall_s"] == 1.5
    assert got["peak_u1"] == pytest.approx(3.0, abs=1e-6) and got["peak_u2"] == 7.0
    assert got["delay_times_x3d_rate"] == pytest.approx(2.0 * 1e-3)
    assert got["rmse"]["x1e"] == pytest.approx(math.sqrt(10000 / 20001 + 0.05 ** 2 * 10001 / 20001))


def test_a_failed_nominal_run_leaves_the_saturation_rows_unrun_and_the_grid_whole(monkeypatch):
    """The saturation limits are multiples of the nominal run's peaks: a controller whose
    nominal run failed gets those rows as not run, every other row runs."""
    submitted = []

    def fake_study(function, cases, cluster, folder, name):
        submitted.extend(cases)
        rows = []
        for c in cases:
            p = c.params
            if p["controller"] == "SMCController" and p["condition"] == "nominal":
                rows.append({"key": c.key, "status": "crashed", "params": p,
                             "message": "the case killed its worker process twice",
                             "result": {}})
            else:
                rows.append({"key": c.key, "status": "ok", "params": p, "result": {
                    "controller": p["controller"], "condition": p["condition"],
                    "ended": "completed", "peak_u1": 2.0, "peak_u2": 3.0, "tracks": True,
                    "rmse": {"x1e": 0.1, "x2e": 0.01, "x3e": 0.02}, "late_max_abs_e": 0.005,
                    "delay_times_x3d_rate": 0.0}})
        return rows

    monkeypatch.setattr(robustness, "ensure_built", lambda: None)
    monkeypatch.setattr(robustness, "run_study", fake_study)
    rows = robustness.run_grid(1.0)
    names = robustness.controllers()
    assert len(rows) == len(names) * len(robustness.CONDITIONS)
    smc = {r["condition"]: r for r in rows if r["controller"] == "SMCController"}
    assert smc["nominal"]["ended"].startswith("crashed: the case killed its worker")
    saturated = [n for n, s in robustness.CONDITIONS.items() if "saturation" in s]
    assert saturated and all(smc[n]["ended"].startswith("not run: its nominal run crashed")
                             for n in saturated)
    ran = {(c.params["controller"], c.params["condition"]) for c in submitted}
    assert not any(("SMCController", n) in ran for n in saturated)
    assert ("SMCController", "sensor delay 1 ms") in ran
    t3 = [c.params for c in submitted if c.params["controller"] == "T3Controller"
          and c.params["condition"] == "saturation x1.0"]
    assert t3[0]["settings"] == {"actuator.u1_limit": 2.0, "actuator.u2_limit": 3.0}
    robustness.table(rows)                  # a table of every row, the unrun ones too
