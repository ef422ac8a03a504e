"""The allocation-free step functions (harness/bench.py measures their speed) against the plain
ones they replace, and that they allocate no arrays per step."""
import math
import tracemalloc

import numpy as np
import pytest

from t3nwr.control import ControllerParams
from t3nwr.controller import InitialState, SampledStep, T3Controller
from t3nwr.fuzzy import T3FLS, T3FLSConfig
from t3nwr.integrate import rk4_over
from t3nwr.model import Plant, paper_plus_sine
from t3nwr.simulate import PAPER_X0

RNG = np.random.default_rng(11)


@pytest.mark.parametrize("unmodelled,max_step", [(0.0, 2.5e-4), (2.0, 1e-3), (0.0, 1e-2)])
def test_plant_step_is_rk4_of_eq53(unmodelled, max_step):
    plant = Plant(unmodelled_amplitude=unmodelled, disturbance=paper_plus_sine(1.5, 0.3, 2.0))
    x0 = np.array([2.5, 0.5, 0.5])
    expected = rk4_over(lambda t, x: plant.derivatives(t, x, 3.0, -2.0), 1.3, x0, 1e-2, max_step)
    assert np.allclose(plant.step(1.3, x0, 3.0, -2.0, 1e-2, max_step), expected,
                       rtol=1e-13, atol=1e-13)


def random_law_state(law):
    z = law.initial_state(InitialState(), PAPER_X0)
    z[:9] += RNG.normal(0.0, 0.3, 9)
    z[9:] = RNG.normal(0.0, 0.5, z.size - 9)
    return z


PARAMS = [ControllerParams(), ControllerParams(measurement_filter_rate=0.0),
          ControllerParams(use_fuzzy=False)]


@pytest.mark.parametrize("params", PARAMS, ids=["paper", "no filter", "no T3-FLS"])
@pytest.mark.parametrize("lead,h,max_step", [(0, 1e-3, 1e-3), (1, 1e-3, 1e-3), (0, 2e-3, 5e-4)])
def test_sampled_step_is_rk4_of_the_law_with_the_error_held(params, lead, h, max_step):
    """What the controller FMU did before it had buffers: RK4 of evaluate() with the error
    e = x - xd(t + lead h) held, the measurement inside the step taken as xd(tau) + e."""
    law = T3Controller(params)
    z = random_law_state(law)
    x, t = (2.56, 0.47, 0.61), 0.4
    xd = rk4_over(law.ref.derivatives, t, z[3:6].copy(), h, max_step) if lead else z[3:6]
    e = np.array(x) - xd
    expected = rk4_over(lambda tau, zz: law.evaluate(tau, zz, zz[3:6] + e)[0], t, z, h, max_step)
    got = SampledStep(law).step(t, z, x, h, max_step, lead, np.empty_like(z))
    assert np.allclose(got, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("params", PARAMS, ids=["paper", "no filter", "no T3-FLS"])
def test_what_the_outputs_keep_for_the_step_changes_nothing(params):
    """A step after outputs() reuses its first stage (and, for a step of the length it was
    told, the T3-FLS of the second): to the bit what a step that evaluates them gives, so that
    reading the FMU's outputs never changes its results."""
    law = T3Controller(params)
    z, x, t = random_law_state(law), (2.56, 0.47, 0.61), 0.4
    alone = SampledStep(law).step(t, z, x, 1e-3, 1e-3, 0, np.empty_like(z))
    expected_outputs = law.evaluate(t, z, z[3:6] + (np.array(x) - z[3:6]))[1]
    for told in (1e-3, 2e-3, None):
        stepper = SampledStep(law)
        outputs = stepper.outputs(t, z, x, told, 1e-3)
        assert np.allclose(outputs, [expected_outputs[name] for name in law.OUTPUTS],
                           rtol=1e-13, atol=1e-12)
        assert np.array_equal(stepper.step(t, z, x, 1e-3, 1e-3, 0, np.empty_like(z), True),
                              alone)


@pytest.mark.parametrize("rate", [10.0, 0.0])
def test_tracked_rates_and_fuzzy_inputs_are_what_rates_into_uses(rate):
    """SampledStep computes a stage's T3-FLS inputs ahead from these: they must be rates_into's
    to the bit (or the inputs ahead would not be the stage's own)."""
    law = T3Controller(ControllerParams(measurement_filter_rate=rate))
    seen = []
    law.fls.regressor = lambda x: seen.append(tuple(x)) or np.zeros(law.fls.n_params)
    for _ in range(50):
        z, t = random_law_state(law), RNG.uniform(0.0, 20.0)
        error = tuple(RNG.normal(0.0, 0.5, 3))
        dz = np.empty_like(z)
        law.rates_into(t, z, None, dz, error)
        u1, u2, _, x1d, x2d, x3d, _, x1_hat, x2_hat = z[:9].tolist()
        assert law.tracked_rates(t, u1, u2, x1d, x2d, x1_hat, x2_hat, error) == tuple(
            dz[[3, 4, 5, 7, 8]].tolist())
        assert law.fuzzy_inputs(x1d, x2d, x3d, x1_hat, x2_hat, error) == seen[-1]


def test_sampled_step_reads_only_what_it_wrote():
    """NaN and inf left in the buffers (never written, or from a step that failed) change
    nothing: the step's result is a product of weights with all rows of one buffer, where a
    row this step had not written would give 0 * inf = NaN."""
    law = T3Controller()
    z, x = random_law_state(law), (2.56, 0.47, 0.61)
    clean = SampledStep(law).step(0.4, z, x, 1e-3, 2.5e-4, 0, np.empty_like(z))
    dirty = SampledStep(law)
    dirty.rows[:] = np.nan
    dirty.rows[2:] = np.inf
    dirty.stage[:] = np.inf
    assert np.array_equal(dirty.step(0.4, z, x, 1e-3, 2.5e-4, 0, np.empty_like(z)), clean)


@pytest.mark.parametrize("sets", [2, 3, 5])
def test_regressors_of_two_points_are_each_ones_own(sets):
    """One evaluation for two inputs (T3FLS.workspace(2)) gives, to the bit, what one
    evaluation per input gives, inside the sets' ranges and beyond them."""
    fls = T3FLS(T3FLSConfig(sets_per_input=sets))
    pair = fls.workspace(2)
    for _ in range(200):
        a, b = (tuple(RNG.uniform([-5.0, -10.0, -2e5], [30.0, 30.0, 3e4])) for _ in range(2))
        om_a, om_b = pair.regressors(a, b)
        assert np.array_equal(om_a, fls.omega(a)) and np.array_equal(om_b, fls.omega(b))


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
    """With 7 sets per input the controller's state is 1381 floats, 11 KiB: one such array per
    step would lift the peak by that much, the plain floats and tuples that come and go by
    about 0.5 KiB (and what else a test worker allocates meanwhile, up to 2 KiB
    seen) by well under half of it."""
    law = T3Controller(fuzzy=T3FLS(T3FLSConfig(sets_per_input=7)))
    z = law.initial_state(InitialState(), PAPER_X0)
    stepper, x = SampledStep(law), (2.5, 0.5, 0.5)
    state = {"t": 0.0, "z": z, "spare": np.empty_like(z)}

    def controller_step():          # as the FMU steps when a master reads its outputs
        stepper.outputs(state["t"], state["z"], x, 1e-3, 1e-3)
        new = stepper.step(state["t"], state["z"], x, 1e-3, 1e-3, 0, state["spare"], True)
        state["z"], state["spare"] = new, state["z"]
        state["t"] += 1e-3

    array_bytes = z.nbytes
    assert peak_bytes_of(controller_step, 200) < array_bytes / 2


def test_a_step_that_raises_leaves_nothing_kept_for_the_next(monkeypatch):
    """The controller FMU's class: outputs read, then a step of two substeps that raises in its
    second (after k1's buffer and the kept T3-FLS were written over) is discarded; the retry
    from the same t, z and x must not reuse them (found by review; injected exception)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmu_src"))
    from t3_controller_fmu import T3Controller as ControllerSlave

    def initialised():
        slave = ControllerSlave(instance_name="c", resources=None)
        slave.setup_experiment(0.0)
        slave.enter_initialization_mode()
        slave.exit_initialization_mode()
        assert slave.do_step(0.0, 2e-3)             # the last step: two substeps of 1e-3
        return slave

    outputs = [vr for vr, v in initialised().vars.items() if v.causality.name == "output"]
    slave, fresh = initialised(), initialised()
    slave.get_real(outputs)                         # kept for a step of 2e-3
    real, calls = slave.law.rates_into, []

    def raising_in_the_second_substep(*args):
        calls.append(1)
        if len(calls) == 5:
            raise OverflowError("injected")
        return real(*args)

    monkeypatch.setattr(slave.law, "rates_into", raising_in_the_second_substep)
    assert not slave.do_step(2e-3, 2e-3)
    monkeypatch.setattr(slave.law, "rates_into", real)
    assert slave.get_real(outputs) == fresh.get_real(outputs)
    assert slave.do_step(2e-3, 1e-3) and fresh.do_step(2e-3, 1e-3)
    assert np.array_equal(slave.z, fresh.z)
