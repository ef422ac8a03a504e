"""harness/engines/execution.py: `run`, the one way a system runs, on every engine: the Result
holds every row as columns, observers see the same rows, a failure mid-run keeps the rows up
to it, `should_stop` ends a run early, the old engine name still works."""
import warnings

import numpy as np
import pytest

import harness
from harness.core.config import PAPER_CONFIG, load_config
from harness.core.errors import CosimError
from harness.core.metrics import tracking_rmse
from harness.core.observers import Observer
from harness.core.tracking import Tracked


class Rows(Observer):
    """Keeps what it is told."""

    def started(self, start):
        self.start, self.rows, self.result = start, [], None

    def observed(self, t, values):
        self.rows.append((t, np.array(values)))

    def finished(self, result):
        self.result = result


@pytest.fixture(scope="module")
def paper(dist):
    return load_config(PAPER_CONFIG, dist)


def test_run_is_the_harness_s_public_call_and_returns_every_row(paper):
    seen = Rows()
    result = harness.run(paper, "master", stop=0.05, step=1e-3, observers=[seen], echo=None)
    assert result.completed and result.ended == "completed"
    assert result.rows == 51 and result.steps == 50 and result.last_time == pytest.approx(0.05)
    assert np.allclose(result.time, np.arange(51) * 1e-3, rtol=0, atol=1e-15)
    assert set(result.columns) == set(result.start.columns) and "controller.u1" in result.columns
    assert result.start.engine == "master" and result.start.algorithm == "gauss-seidel"
    assert result.wall_s > 0 and set(result.step_us) == {"plant", "controller"}
    # the observer saw the rows the Result holds, and the Result at the end
    assert len(seen.rows) == 51 and seen.result is result
    for k, (t, values) in enumerate(seen.rows):
        assert t == result.time[k]
        assert np.array_equal(values, [result.columns[c][k] for c in result.start.columns])
    assert result["time"] is result.time
    with pytest.raises(KeyError, match="no column 'plant.nothing'"):
        result["plant.nothing"]


def test_the_reference_engine_runs_the_same_system_through_the_same_call(paper):
    fmus = harness.run(paper, "master", stop=0.5, step=1e-3, echo=None)
    reference = harness.run(paper, "reference", stop=0.5, step=1e-3)
    assert reference.start.algorithm == "monolithic-rk4" and reference.completed
    assert set(fmus.columns) >= set(reference.columns)
    a, b = tracking_rmse(fmus), tracking_rmse(reference)
    assert list(a) == ["x1e", "x2e", "x3e"]
    for key in a:
        assert a[key] == pytest.approx(b[key], rel=0.05)


def test_a_failure_mid_run_keeps_the_rows_up_to_it(paper):
    # the plant's disturbance made to blow the state up: the controller refuses non-finite x
    seen = Rows()
    result = harness.run(paper, "master", stop=2.0, step=1e-3, observers=[seen], echo=None,
                         settings={("plant", "x1_start"): 1e300, ("plant", "x2_start"): 1e300})
    if result.completed:
        pytest.fail("a plant started at 1e300 was expected to fail the run")
    assert result.ended.startswith("error: ") and seen.result is result
    assert result.rows == len(seen.rows) >= 1
    with pytest.raises(CosimError, match=result.ended.removeprefix("error: ")[:30]):
        result.check()


def test_should_stop_ends_the_run_early_and_says_why(paper):
    count = [0]

    def stop_after_ten():
        count[0] += 1
        return "told" if count[0] > 10 else None

    result = harness.run(paper, "master", stop=1.0, step=1e-3, should_stop=stop_after_ten,
                         echo=None, native=False)
    assert not result.completed and 1 <= result.rows < 1001
    assert result.ended == f"interrupted (told) at t = {result.last_time:.6g} s"


def test_failures_before_the_first_row_raise_and_leave_observers_untold(paper, tmp_path):
    seen = Rows()
    with pytest.raises(CosimError, match="unknown engine 'fast'"):
        harness.run(paper, "fast", stop=0.01, step=1e-3, observers=[seen])
    with pytest.raises(CosimError, match="not a whole number of steps"):
        harness.run(paper, "master", stop=0.0105, step=1e-3, observers=[seen])
    broken = load_config(PAPER_CONFIG, paper.fmus["plant"].parent)
    broken.tracking = [Tracked("x9e", "plant.x9", "controller.x1d")]
    with pytest.raises(CosimError, match="the tracked column plant.x9 is not an output"):
        harness.run(broken, "master", stop=0.01, step=1e-3, observers=[seen], echo=None)
    missing = load_config(PAPER_CONFIG, tmp_path)
    with pytest.raises(CosimError, match="FMU file not found"):
        harness.run(missing, "master", stop=0.01, step=1e-3, observers=[seen])
    assert not hasattr(seen, "start")


def test_the_old_engine_name_runs_our_master_with_a_deprecation_warning(paper):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = harness.run(paper, "fmpy", stop=0.01, step=1e-3, echo=None)
    assert result.start.engine == "master" and result.completed
    assert any(issubclass(w.category, DeprecationWarning) and "'master'" in str(w.message)
               for w in caught)


def test_a_system_file_runs_by_its_path_and_its_experiment(dist, tmp_path):
    text = PAPER_CONFIG.read_text().replace('"NWRPlant.fmu"', f'"{dist / "NWRPlant.fmu"}"') \
        .replace('"T3Controller.fmu"', f'"{dist / "T3Controller.fmu"}"')
    path = tmp_path / "paper.toml"
    path.write_text(text + "\n[experiment]\nstop = 0.02\nstep = 0.002\n")
    result = harness.run(path, echo=None)
    assert (result.start.stop, result.start.step, result.rows) == (0.02, 0.002, 11)
