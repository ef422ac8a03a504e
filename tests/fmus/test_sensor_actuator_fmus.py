"""The Sensor and Actuator FMUs stepped by hand through plain fmpy (tests/fmus/fmu_child.py):
each does what its parameters say."""
import numpy as np
import pytest

from conftest import run_child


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
