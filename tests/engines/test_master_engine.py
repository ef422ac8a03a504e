"""harness/engines/master.py: the master engine, our masters (harness/core/algorithm.py) on the
controller and plant FMUs, against the in-process reference simulation of the same
mathematics; the sample lead it sets from the stepping order; MasterEngine, and its runs
through harness.run."""
import numpy as np
import pytest

from harness.core.config import PAPER_CONFIG, load_config
from harness.core.errors import CosimError
from harness.core.algorithm import MASTERS
from harness.core.metrics import SIMULATE_TRACKING, tracking_rmse
from harness.engines.execution import run
from harness.engines.master import MasterEngine, sample_leads
from conftest import run_child
from t3nwr.paper import TABLE2
from t3nwr.simulate import simulate

PAPER = dict(zip(("x1e", "x2e", "x3e"), TABLE2["proposed"][:3]))


def errors(cols):
    return np.stack([cols[f"controller.e{i}"] for i in (1, 2, 3)], axis=1)


def states(cols):
    return np.stack([cols[f"plant.x{i}"] for i in (1, 2, 3)], axis=1)


def late_max(t, cols, t_from=10.0):
    return float(np.abs(errors(cols)[t >= t_from]).max())


def on_master(system, master, stop, step, settings=None):
    """(time, columns, wall) of a run on our master that completes."""
    result = run(system, "master", stop, step, master=master, settings=settings,
                 echo=None).check()
    return result.time, result.columns, result.wall_s


@pytest.fixture(scope="module")
def system(dist):
    paper = load_config(PAPER_CONFIG, dist)
    return paper


@pytest.fixture(scope="module")
def paper_runs(system):
    """20 s at 1 ms: the reference simulation and each master."""
    ref = simulate(stop=20.0, step=1e-3)
    return ref, {m: on_master(system, m, 20.0, 1e-3) for m in MASTERS}


@pytest.mark.slow
@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.slow
def test_cosim_rmse_within_2_percent_of_reference(paper_runs, master):
    ref, runs = paper_runs
    t, cols, _ = runs[master]
    assert t[-1] == pytest.approx(20.0) and len(t) == 20001
    rmse = np.sqrt(np.mean(errors(cols) ** 2, axis=0))
    for i, key in enumerate(("x1e", "x2e", "x3e")):
        assert rmse[i] == pytest.approx(tracking_rmse(ref, SIMULATE_TRACKING)[key],
                                        rel=0.02), key


@pytest.mark.slow
@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.slow
def test_cosim_meets_the_reference_bounds(paper_runs, master):
    _, runs = paper_runs
    t, cols, _ = runs[master]
    rmse = np.sqrt(np.mean(errors(cols) ** 2, axis=0))
    assert all(rmse[i] <= PAPER[k] for i, k in enumerate(PAPER)), rmse
    assert late_max(t, cols) < 0.1
    assert all(np.all(np.isfinite(c)) for c in cols.values())


@pytest.mark.slow
def test_recorded_errors_are_plant_minus_reference_at_the_same_instant(paper_runs):
    _, runs = paper_runs
    t, cols, _ = runs["gauss-seidel"]
    xd = np.stack([cols[f"controller.x{i}d"] for i in (1, 2, 3)], axis=1)
    assert np.array_equal(errors(cols), states(cols) - xd)


# 1.5 s of the paper's run: it holds rows (12, from 1.222 s) where a step from t = k h that
# reused the outputs' evaluation at (k - 1) h + h, one rounding off, gives u1 or u2 other bits
STRETCH = 1.5


@pytest.mark.parametrize("reads", ["unevaluated", "all"])
def test_our_master_records_what_a_plain_fmpy_master_reads(system, dist, reads):
    """Our master (the loop in C) reads every output at every communication point; a plain
    FMPy master in a child process, in the same order at the same t = k h, reads only the
    states and errors, or every output too.  Both record the same values, to the bit: which
    outputs a master reads (the law's, which evaluate it) never changes the steps after."""
    ours = run(system, "master", STRETCH, 1e-3, echo=None).check().columns
    theirs = run_child("recorded_loop", dist, STRETCH, reads)
    assert "failed_at" not in theirs, theirs
    assert "controller.u2" in theirs and set(theirs) <= set(ours)
    for name, values in theirs.items():
        differ = np.flatnonzero(np.asarray(values).view(np.int64) != ours[name].view(np.int64))
        assert differ.size == 0, f"{name}: {differ.size} rows differ, from t = {differ[0]} ms"


def plant_first(dist):
    system = load_config(PAPER_CONFIG, dist)
    system.order = ["plant", "controller"]
    return system


@pytest.mark.slow
def test_plant_first_gauss_seidel_tracks(dist):
    """Our master tells the controller that its input is the plant state at t + h."""
    t, cols, _ = on_master(plant_first(dist), "gauss-seidel", 12.0, 1e-3)
    assert late_max(t, cols) < 0.1


@pytest.mark.slow
def test_plant_first_without_the_sample_lead_shows_the_timing_error(dist):
    """docs/paper-deviations.md, defect 7: a measurement one step ahead of the reference gives a false x3
    error of about x3d' h, which the loop turns into a real one (x3d' ~ -0.65 per ms at 6 s)."""
    settings = {("controller", "input_sample_lead"): 0.0}
    t, cols, _ = on_master(plant_first(dist), "gauss-seidel", 7.0, 1e-3, settings)
    assert np.abs(cols["controller.e3"][t >= 5.0]).max() > 0.2


# ---- the engine's own pieces ------------------------------------------------------------------

@pytest.mark.parametrize("order, algorithm, lead", [
    (["controller", "plant"], "gauss-seidel", 0.0), (["plant", "controller"], "gauss-seidel", 1.0),
    (["plant", "controller"], "jacobi", 0.0), (["controller", "plant"], "jacobi", 0.0)])
def test_sample_lead_is_one_when_every_source_steps_first(dist, order, algorithm, lead):
    """Only the controller declares input_sample_lead (and has inputs): 1 when the plant steps
    before it under Gauss-Seidel, its x then the values at t + h."""
    system = load_config(PAPER_CONFIG, dist)
    system.order = order
    engine = MasterEngine(system, 0.01, 1e-3, algorithm, echo=None)
    try:
        assert sample_leads(engine.master) == {("controller", "input_sample_lead"): lead}
        assert engine.columns[:3] == ["plant.x1", "plant.x2", "plant.x3"]
        assert (engine.name, engine.info) == ("master", {})
    finally:
        engine.free()


def test_a_setting_overrides_the_system_which_overrides_the_sample_lead(dist):
    system = load_config(PAPER_CONFIG, dist)
    system.parameters[("plant", "x1_start")] = 3.0
    _, cols, _ = on_master(system, "gauss-seidel", 2e-3, 1e-3)
    _, overridden, _ = on_master(system, "gauss-seidel", 2e-3, 1e-3,
                                 {("plant", "x1_start"): 2.0})
    assert cols["plant.x1"][0] == 3.0 and overridden["plant.x1"][0] == 2.0


def test_a_run_gives_every_row_and_each_fmus_step_time(dist):
    system = load_config(PAPER_CONFIG, dist)
    result = run(system, "master", 0.01, 1e-3, master="jacobi", echo=None)
    assert result.completed and np.array_equal(result.time, np.arange(11) * 1e-3)
    assert result.wall_s > 0 and result.start.algorithm == "jacobi"
    assert all(len(c) == 11 for c in result.columns.values())
    assert "controller.psi3" in result.columns
    assert sorted(result.step_us) == ["controller", "plant"]
    assert all(v > 0 for v in result.step_us.values())


def test_a_failed_run_ends_in_the_fmus_error_with_its_rows_and_step_times(dist):
    system = load_config(PAPER_CONFIG, dist)
    result = run(system, "master", 0.01, 1e-3, settings={("controller", "k"): -1.0},
                 echo=None)
    assert result.ended.startswith("error: FMU controller: fmi2DoStep returned discard at "
                                   "t = 0 s")
    assert result.rows == 1 and sorted(result.step_us) == ["controller", "plant"]
    with pytest.raises(CosimError, match="FMU controller: fmi2DoStep returned discard"):
        result.check()


def test_a_bad_time_grid_is_refused_before_any_fmu_loads(tmp_path):
    system = load_config(PAPER_CONFIG, tmp_path)        # no FMU files there
    with pytest.raises(CosimError, match="whole number of steps"):
        MasterEngine(system, 0.0105, 1e-3)

