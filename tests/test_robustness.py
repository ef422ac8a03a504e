"""The loop with the Sensor and Actuator FMUs (harness/configs/sensor_actuator.toml): each
FMU's behaviour by hand, then the controller under noise, saturation and delay, 1 ms steps."""
import numpy as np
import pytest

from conftest import run_child
from harness.core.config import load_config
from harness.engines.master import simulate_system
from harness.core.tracking import true_errors
from harness.studies.robustness import CONFIG
from t3nwr.simulate import simulate


def test_sensor_and_actuator_do_what_their_parameters_say(dist):
    r = run_child("sensor_actuator", dist)
    assert r["delayed"] == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]        # 2 ms = 2 steps of delay
    same, again, other = r["noise"]
    assert same == again and same != other                       # seeded
    assert 0.006 < np.std(same) < 0.014 and abs(np.mean(same)) < 0.003   # input x2 = 0
    assert r["quantised"] == 0.5                                 # 0.6 to a multiple of 0.25
    assert r["saturated"] == 2.0
    assert r["lagged"] == pytest.approx(1.0 - 3.0 * np.exp(-0.1), abs=1e-12)
    assert r["rate_limited"] == pytest.approx(3.1, abs=1e-12)   # 3 + 100 /s2 * 1 ms
    assert r["wrong_type"]["step"] == 0 and "not of type Real" in r["wrong_type"]["logs"][0]


@pytest.fixture(scope="module")
def system(dist):
    return load_config(CONFIG, dist)


def true_late_max(system, t, cols, t_from=10.0):
    return float(np.abs(true_errors(cols, system.tracking)[t >= t_from]).max())


def test_noise_and_saturation_keep_the_bound(system):
    """Sensor noise sd 0.01 and actuator saturation at 2.5 times the nominal peak |u|."""
    nominal = simulate(stop=20.0, step=1e-3)
    peak = [float(np.abs(nominal.columns[u]).max()) for u in ("u1", "u2")]
    settings = {("sensor", "noise_std"): 0.01, ("actuator", "u1_limit"): 2.5 * peak[0],
                ("actuator", "u2_limit"): 2.5 * peak[1]}
    t, cols, _ = simulate_system(system, "gauss-seidel", 20.0, 1e-3, settings)
    assert true_late_max(system, t, cols) < 0.1
    assert np.abs(cols["actuator.u2"]).max() <= 2.5 * peak[1]


def test_without_the_measurement_filter_noise_breaks_the_bound(system):
    settings = {("sensor", "noise_std"): 0.01, ("controller", "measurement_filter_rate"): 0.0}
    t, cols, _ = simulate_system(system, "gauss-seidel", 12.0, 1e-3, settings)
    assert true_late_max(system, t, cols) > 0.1


def test_a_sensor_delay_costs_about_x3d_rate_times_the_delay(system):
    t, cols, _ = simulate_system(system, "gauss-seidel", 12.0, 1e-3, {("sensor", "delay"): 1e-3})
    late = t >= 10.0
    x3d_rate = np.abs(np.gradient(cols["controller.x3d"], t))[late].max()
    assert true_late_max(system, t, cols) == pytest.approx(x3d_rate * 1e-3, rel=0.2)
