"""harness/studies/figures.py: the PNG plots in the layout of the paper's Figures 5-8, from a
small synthetic results.csv."""
import csv

import numpy as np
import pytest

from harness.core.tracking import Tracked
from harness.studies.figures import plot_all, read_results

TRACKING = [Tracked(f"x{i}e", f"plant.x{i}", f"controller.x{i}d", f"controller.e{i}")
            for i in (1, 2, 3)]


def write_results(path, names):
    t = np.linspace(0.0, 1.0, 51)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time"] + names)
        for k, tk in enumerate(t):
            w.writerow([repr(float(tk))] + [repr(float(np.sin(tk + j) + k * 1e-3))
                                     for j in range(len(names))])
    return path


STATES = [f"plant.x{i}" for i in (1, 2, 3)] + [f"controller.x{i}d" for i in (1, 2, 3)]


def test_read_results_gives_the_columns_by_name(tmp_path):
    d = read_results(write_results(tmp_path / "r.csv", STATES))
    assert list(d) == ["time"] + STATES and d["time"].shape == (51,)
    assert d["time"][-1] == 1.0 and d["plant.x2"][0] == pytest.approx(np.sin(1.0))
    (tmp_path / "h.csv").write_text("time,plant.x1\r\n")
    empty = read_results(tmp_path / "h.csv")
    assert list(empty) == ["time", "plant.x1"] and empty["plant.x1"].shape == (0,)


@pytest.mark.slow
def test_all_four_figures_with_controls_and_surfaces(tmp_path):
    names = STATES + ["controller.u1", "controller.u2", "controller.s", "controller.psi1",
                      "controller.psi2", "controller.psi3"]
    written = plot_all(write_results(tmp_path / "results.csv", names), tmp_path, TRACKING)
    assert [p.name for p in written] == ["fig5_trajectories.png", "fig6_errors.png",
                                         "fig7_controls.png", "fig8_surfaces.png"]
    assert all(p.parent == tmp_path and p.stat().st_size > 10_000 for p in written)


@pytest.mark.slow
def test_only_figures_5_and_6_without_u_or_psi_columns(tmp_path):
    written = plot_all(write_results(tmp_path / "results.csv", STATES), tmp_path, TRACKING)
    assert [p.name for p in written] == ["fig5_trajectories.png", "fig6_errors.png"]
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["fig5_trajectories.png",
                                                              "fig6_errors.png"]


def test_the_controls_are_those_of_the_fmu_of_the_references(tmp_path):
    """u1 of another FMU is not the controller's: no Fig. 7; a surface alone gives Fig. 8."""
    names = STATES + ["actuator.u1", "controller.s"]
    written = plot_all(write_results(tmp_path / "results.csv", names), tmp_path, TRACKING)
    assert [p.name for p in written] == ["fig5_trajectories.png", "fig6_errors.png",
                                         "fig8_surfaces.png"]


def test_no_figures_without_tracking(tmp_path):
    assert plot_all(write_results(tmp_path / "results.csv", STATES), tmp_path, []) == []
    assert list(tmp_path.glob("*.png")) == []


def test_a_run_plots_as_its_results_csv_does(tmp_path):
    """plot_all takes a Result as it takes the run's results.csv: the same figures."""
    from types import SimpleNamespace

    path = write_results(tmp_path / "results.csv", STATES)
    d = read_results(path)
    run = SimpleNamespace(time=d.pop("time"), columns=d)
    (tmp_path / "csv").mkdir()
    (tmp_path / "run").mkdir()
    from_csv = plot_all(path, tmp_path / "csv", TRACKING)
    from_run = plot_all(run, tmp_path / "run", TRACKING)
    assert [p.name for p in from_csv] == [p.name for p in from_run] and from_run
    for a, b in zip(from_csv, from_run):
        assert a.read_bytes() == b.read_bytes()
