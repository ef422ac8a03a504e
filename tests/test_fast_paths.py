"""The allocation-free step functions (harness/bench.py measures their speed) against the plain
ones they replace, and that they allocate no arrays per step."""
import math
import tracemalloc

import numpy as np
import pytest

from t3nwr.controller import InitialState, T3Controller
from t3nwr.fuzzy import T3FLS, T3FLSConfig
from t3nwr.integrate import RK4, rk4_over
from t3nwr.model import Plant, paper_plus_sine
from t3nwr.simulate import PAPER_X0

RNG = np.random.default_rng(11)


def test_rk4_buffers_integrate_as_rk4_over():
    a = RNG.normal(size=(6, 6))

    def rhs(t, y):
        return np.tanh(a @ y) + math.sin(3 * t)

    def rates_into(t, y, dy):
        dy[:] = rhs(t, y)

    y0 = RNG.normal(size=6)
    for h, max_step in ((1e-2, 1e-2), (1e-2, 2.5e-3), (3e-3, 1e-3)):
        expected = rk4_over(rhs, 0.7, y0, h, max_step)
        got = RK4(6).over(rates_into, 0.7, y0, h, max_step, np.empty(6))
        assert np.allclose(got, expected, rtol=1e-14, atol=1e-15)


def test_rk4_uses_given_first_stage_instead_of_evaluating():
    calls = []

    def rates_into(t, y, dy):
        calls.append(t)
        dy[:] = -y

    y0 = np.ones(3)
    k1 = -y0
    with_k1 = RK4(3).over(rates_into, 0.0, y0, 1e-2, 1e-2, np.empty(3), k1)
    assert calls == [5e-3, 5e-3, 1e-2]
    assert np.array_equal(with_k1, RK4(3).over(rates_into, 0.0, y0, 1e-2, 1e-2, np.empty(3)))


def test_rk4_step_reads_only_what_it_wrote():
    """NaN and inf left in the buffers (never written, or from a step that failed) change
    nothing: a stage's state is a product of weights with the buffer's rows, where a row this
    step has not written would give 0 * inf = NaN."""
    def rates_into(t, y, dy):
        dy[:] = -y + t

    y0 = np.array([1.0, -2.0, 0.5])
    clean = RK4(3).over(rates_into, 0.0, y0, 1e-2, 2.5e-3, np.empty(3))
    for k1 in (None, -y0):
        dirty = RK4(3)
        dirty.rows[:] = np.nan
        dirty.rows[2:] = np.inf
        got = dirty.over(rates_into, 0.0, y0, 1e-2, 2.5e-3, np.empty(3), k1)
        assert np.array_equal(got, clean)


@pytest.mark.parametrize("unmodelled,max_step", [(0.0, 2.5e-4), (2.0, 1e-3), (0.0, 1e-2)])
def test_plant_step_is_rk4_of_eq53(unmodelled, max_step):
    plant = Plant(unmodelled_amplitude=unmodelled, disturbance=paper_plus_sine(1.5, 0.3, 2.0))
    x0 = np.array([2.5, 0.5, 0.5])
    expected = rk4_over(lambda t, x: plant.derivatives(t, x, 3.0, -2.0), 1.3, x0, 1e-2, max_step)
    assert np.allclose(plant.step(1.3, x0, 3.0, -2.0, 1e-2, max_step), expected,
                       rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("lead", [0, 1])
def test_sampled_step_is_rk4_of_the_law_with_the_error_held(lead):
    """What the controller FMU did before it had buffers: RK4 of evaluate() with the error
    e = x - xd(t + lead h) held, the measurement inside the step taken as xd(tau) + e."""
    law = T3Controller()
    z = law.initial_state(InitialState(), PAPER_X0)
    z[9:] = RNG.normal(0.0, 0.5, z.size - 9)
    x, t, h = (2.56, 0.47, 0.61), 0.4, 1e-3
    xd = rk4_over(law.ref.derivatives, t, z[3:6].copy(), h, h) if lead else z[3:6]
    e = np.array(x) - xd
    expected = rk4_over(lambda tau, zz: law.evaluate(tau, zz, zz[3:6] + e)[0], t, z, h, h)
    got = law.sampled_step(t, z, x, h, h, lead, np.empty_like(z), RK4(z.size))
    assert np.allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_regressor_is_omega_and_reused_buffer():
    fls = T3FLS(T3FLSConfig(sets_per_input=4))
    first = fls.regressor((3.0, 2.0, -50.0))
    kept = first.copy()
    second = fls.regressor((10.0, 5.0, -7e4))
    assert second is first and not np.array_equal(kept, second)
    assert np.array_equal(fls.omega((3.0, 2.0, -50.0)), kept)


def peak_bytes_of(run, calls):
    """Peak traced memory above the start while run() is called `calls` times."""
    run()                                   # warm up: lazily built buffers, caches
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        for _ in range(calls):
            run()
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def test_controller_step_allocates_no_arrays():
    """With 5 sets per input the controller's state is 509 floats, 4 KiB: one such array per
    step would lift the peak by that much, the plain floats and tuples that come and go
    by well under half of it."""
    law = T3Controller(fuzzy=T3FLS(T3FLSConfig(sets_per_input=5)))
    z = law.initial_state(InitialState(), PAPER_X0)
    out, rk4, rates = np.empty_like(z), RK4(z.size), np.empty_like(z)
    x = (2.5, 0.5, 0.5)
    state = {"t": 0.0, "z": z, "spare": out}

    def controller_step():
        law.rates_into(state["t"], state["z"], x, rates)
        new = law.sampled_step(state["t"], state["z"], x, 1e-3, 1e-3, 0, state["spare"], rk4,
                               rates)
        state["z"], state["spare"] = new, state["z"]
        state["t"] += 1e-3

    array_bytes = z.nbytes
    assert peak_bytes_of(controller_step, 200) < array_bytes / 2
