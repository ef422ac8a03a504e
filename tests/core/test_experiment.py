"""harness/core/experiment.py: the time grid of a fixed-step run."""
import pytest

from harness.core.errors import CosimError
from harness.core.experiment import steps_for


@pytest.mark.parametrize("stop, step, n", [(20.0, 1e-3, 20000), (0.3, 0.1, 3), (1.0, 1.0, 1),
                                           (0.01, 1e-3, 10), (1e5, 1e-3, 100_000_000)])
def test_steps_for_counts_the_steps_despite_rounding(stop, step, n):
    assert steps_for(stop, step) == n


@pytest.mark.parametrize("stop, step", [(0.0105, 1e-3), (1.0, 0.3), (0.0, 1e-3),
                                        (-1.0, 1e-3), (1e-4, 1e-3), (1.0, -0.5)])
def test_a_stop_that_is_not_a_whole_positive_number_of_steps_is_refused(stop, step):
    with pytest.raises(CosimError, match=f"stop {stop} s is not a whole number of steps of "
                                         f"{step} s"):
        steps_for(stop, step)
