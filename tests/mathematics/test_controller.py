"""t3nwr.controller: the proposed controller's ODE, and its sampled step SampledStep (the
controller FMU's) against the plain reference_step, which it must equal; SampledStep's
buffers, and that a step allocates no arrays."""
import tracemalloc

import numpy as np
import pytest

from t3nwr.control import ControllerParams
from t3nwr.controller import (N_FIXED, InitialState, SampledStep, T3Law,
                              reference_step)
from t3nwr.fuzzy import T3FLS, T3FLSConfig
from t3nwr.integrate import rk4_over, rk4_step, substeps
from t3nwr.paper import PLANT_X0

RNG = np.random.default_rng(11)


def random_law_state(law):
    z = law.initial_state(InitialState(), PLANT_X0)
    z[:9] += RNG.normal(0.0, 0.3, 9)
    z[9:] = RNG.normal(0.0, 0.5, z.size - 9)
    return z


PARAMS = [ControllerParams(), ControllerParams(measurement_filter_rate=0.0),
          ControllerParams(use_fuzzy=False)]
LAWS = {"paper": lambda: T3Law(),
        "no filter": lambda: T3Law(ControllerParams(measurement_filter_rate=0.0)),
        "no T3-FLS": lambda: T3Law(ControllerParams(use_fuzzy=False)),
        "neither": lambda: T3Law(ControllerParams(measurement_filter_rate=0.0,
                                                         use_fuzzy=False)),
        "4 sets, 3 slices": lambda: T3Law(
            fuzzy=T3FLS(T3FLSConfig(sets_per_input=4, n_slices=3)))}
STEPS = [(1e-3, 1e-3), (2e-3, 5e-4), (1e-3, 3e-4), (5e-3, 1e-3), (1e-3, 1e-2)]


def textbook_step(law, t, z, x, h, max_step, lead):
    """RK4 written here again, substep by substep: e = x - xd(t + lead h) held, the
    measurement inside the step xd(tau) + e."""
    n, dt = substeps(h, max_step)
    xd = np.array(z[3:6], float)
    for i in range(n if lead else 0):
        xd = rk4_step(law.ref.derivatives, t + i * dt, xd, dt)
    e = np.array(x) - xd
    y = np.array(z, float)
    for i in range(n):
        y = rk4_step(lambda tau, zz: law.evaluate(tau, zz, zz[3:6] + e)[0], t + i * dt, y, dt)
    return y


@pytest.mark.parametrize("law_name", list(LAWS))
@pytest.mark.parametrize("lead", [0, 1])
@pytest.mark.parametrize("h,max_step", STEPS)
def test_reference_step_is_textbook_rk4_with_the_error_held(law_name, lead, h, max_step):
    law = LAWS[law_name]()
    z, x, t = random_law_state(law), (2.56, 0.47, 0.61), 0.4
    expected = textbook_step(law, t, z, x, h, max_step, lead)
    assert np.array_equal(reference_step(law, t, z, x, h, max_step, lead), expected)


@pytest.mark.parametrize("law_name", list(LAWS))
@pytest.mark.parametrize("lead", [0, 1])
@pytest.mark.parametrize("h,max_step", STEPS)
def test_sampled_step_is_the_reference_step(law_name, lead, h, max_step):
    """The fast step (two stages' T3-FLS in one evaluation, stages computed ahead, buffers)
    equals the plain one, at several times and states."""
    law = LAWS[law_name]()
    stepper = SampledStep(law)
    for t in (0.0, 0.4, 7.3):
        z = random_law_state(law)
        x = tuple(z[3:6] + RNG.normal(0.0, 0.2, 3))
        expected = reference_step(law, t, z, x, h, max_step, lead)
        got = stepper.step(t, z, x, h, max_step, lead, np.empty_like(z))
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("params", PARAMS, ids=["paper", "no filter", "no T3-FLS"])
@pytest.mark.parametrize("lead,h,max_step", [(0, 1e-3, 1e-3), (1, 1e-3, 1e-3), (0, 2e-3, 5e-4)])
def test_sampled_step_is_rk4_of_the_law_with_the_error_held(params, lead, h, max_step):
    """RK4 of evaluate() with the error e = x - xd(t + lead h) held, the measurement inside
    the step taken as xd(tau) + e: what reference_step computes, to the bit."""
    law = T3Law(params)
    z = random_law_state(law)
    x, t = (2.56, 0.47, 0.61), 0.4
    xd = rk4_over(law.ref.derivatives, t, z[3:6].copy(), h, max_step) if lead else z[3:6]
    e = np.array(x) - xd
    expected = rk4_over(lambda tau, zz: law.evaluate(tau, zz, zz[3:6] + e)[0], t, z, h, max_step)
    got = SampledStep(law).step(t, z, x, h, max_step, lead, np.empty_like(z))
    assert np.allclose(got, expected, rtol=1e-12, atol=1e-12)
    assert np.array_equal(reference_step(law, t, z, x, h, max_step, lead), expected)


@pytest.mark.parametrize("params", PARAMS, ids=["paper", "no filter", "no T3-FLS"])
def test_what_the_outputs_keep_for_the_step_changes_nothing(params):
    """A step after outputs() reuses its first stage (and, for a step of the length it was
    told, the T3-FLS of the second): to the bit what a step that evaluates them gives, so that
    reading the FMU's outputs never changes its results."""
    law = T3Law(params)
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
    law = T3Law(ControllerParams(measurement_filter_rate=rate))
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
    law = T3Law()
    z, x = random_law_state(law), (2.56, 0.47, 0.61)
    clean = SampledStep(law).step(0.4, z, x, 1e-3, 2.5e-4, 0, np.empty_like(z))
    dirty = SampledStep(law)
    dirty.rows[:] = np.nan
    dirty.rows[2:] = np.inf
    dirty.stage[:] = np.inf
    assert np.array_equal(dirty.step(0.4, z, x, 1e-3, 2.5e-4, 0, np.empty_like(z)), clean)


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
    step would lift the peak by that much; the plain floats and tuples that come and go, and
    what else a test worker allocates meanwhile, by well under half of it."""
    law = T3Law(fuzzy=T3FLS(T3FLSConfig(sets_per_input=7)))
    z = law.initial_state(InitialState(), PLANT_X0)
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
    from the same t, z and x must not reuse them (an injected exception)."""
    from fmu_src.t3_controller_fmu import T3Controller as ControllerSlave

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


@pytest.mark.parametrize("start", [0.0, 0.3])
@pytest.mark.parametrize("clock", ["k h", "sum"])
def test_a_step_reuses_the_outputs_exactly_where_it_starts_at_them(clock, start):
    """The controller FMU's class, driven by a master that reads every output and then steps
    from t = start + k h (ours) or from the sum of its steps.  A step reuses the outputs'
    evaluation where it starts at the instance's time, and only there (a t one rounding off
    reuses nothing); the instance's time after a step is the next step's t at every step of
    the first master, and at all but a few of the second, whose sum leaves the grid early."""
    from fmu_src.t3_controller_fmu import T3Controller as ControllerSlave

    slave = ControllerSlave(instance_name="c", resources=None)
    slave.setup_experiment(start)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    outputs = [vr for vr, v in slave.vars.items() if v.causality.name == "output"]
    step, reused, on_time = slave._step.step, [], []

    def noting(*args):
        reused.append(args[-1])
        return step(*args)

    slave._step.step = noting
    h, t = 1e-3, start
    for k in range(3000):
        t = start + k * h if clock == "k h" else t
        on_time.append(slave.time == t)
        slave.get_real(outputs)
        assert slave.do_step(t, h)
        t += h
    assert reused[1:] == on_time[1:]        # the first step: the measurement filter starts
    assert on_time.count(False) <= (0 if clock == "k h" else 10)

def test_fuzzy_weights_stop_at_their_bound():
    """Projection of eq. 24: a weight at the bound does not grow outward, and can come back."""
    c = T3Law(ControllerParams(fuzzy_parameter_bound=1.0))
    z = c.initial_state(None, (2.5, 0.5, 0.5))
    z[2] = 0.6                  # s = eta - x3 = 0.1: a disturbance estimate the weights learn
    x = np.array([2.5, 0.5, 0.5])
    free = c.evaluate(0.5, z, x)[0][N_FIXED:]
    moving = np.flatnonzero(free)
    assert moving.size > 0
    z[N_FIXED:] = np.sign(free) * 1.0            # every weight at the bound, pushed outward
    assert not np.any(c.evaluate(0.5, z, x)[0][N_FIXED:])
    z[N_FIXED:] = -np.sign(free) * 1.0           # at the bound, pushed inward: free to move
    assert np.count_nonzero(c.evaluate(0.5, z, x)[0][N_FIXED:]) == moving.size


# --- the ODE itself ------------------------------------------------------------------------
def test_initial_state_is_the_initial_values_and_the_first_measurement():
    law = T3Law()
    init = InitialState(u1=1.5, u2=-0.5, eta=0.2, xd=(1.0, 2.0, 3.0))
    z = law.initial_state(init, (4.0, 5.0, 6.0))
    assert z.size == N_FIXED + law.fls.n_params
    # the observer starts at the measured x3 (s(0) = 0), the filter at the measured x1, x2
    assert z[:N_FIXED].tolist() == [1.5, -0.5, 6.0, 1.0, 2.0, 3.0, 0.0, 4.0, 5.0]
    assert not np.any(z[N_FIXED:])
    assert law.initial_state(init)[[2, 7, 8]].tolist() == [3.0, 1.0, 2.0]   # none: at xd(0)
    given = T3Law(ControllerParams(observer_starts_at_measurement=False))
    assert given.initial_state(init, (4.0, 5.0, 6.0))[2] == 0.2           # eta(0) as given


def test_evaluate_is_rates_into_and_its_outputs():
    law = T3Law()
    z, t = random_law_state(law), 3.1
    x = (z[3] + 0.1, z[4] - 0.2, z[5] + 0.3)
    dz, outputs = law.evaluate(t, z, x)
    into = np.empty_like(z)
    values = law.rates_into(t, z, x, into)
    assert np.array_equal(dz, into)
    assert list(outputs) == list(T3Law.OUTPUTS)
    assert list(outputs.values()) == list(values)
    assert (outputs["e1"], outputs["e2"], outputs["e3"]) == (x[0] - z[3], x[1] - z[4],
                                                             x[2] - z[5])
    assert outputs["s"] == z[2] - x[2]                               # eq. 33
    assert (dz[0], dz[1]) == (outputs["v1"], outputs["v2"])          # u' = v


def test_reference_entries_follow_eq54():
    law = T3Law()
    z, t = random_law_state(law), 2.2
    dz, _ = law.evaluate(t, z, PLANT_X0)
    np.testing.assert_array_equal(dz[3:6], law.ref.derivatives(t, z[3:6]))


def test_without_the_reference_prior_f_hat_is_the_t3fls_alone():
    law, bare = T3Law(), T3Law(f_prior="none")
    z = random_law_state(law)
    x = tuple(z[3:6] + 0.1)
    t3 = float(z[N_FIXED:] @ law.fls.omega((z[7], z[8], x[2])))
    assert bare.evaluate(1.0, z, x)[1]["f_hat"] == pytest.approx(t3, rel=1e-12)
    assert law.evaluate(1.0, z, x)[1]["f_hat"] != pytest.approx(t3, rel=1e-3)
    with pytest.raises(ValueError, match="f_prior"):
        T3Law(f_prior="plant")
