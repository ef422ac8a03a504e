"""harness/engines/libcosim.py: the libcosim engine (the Open Simulation Platform's libcosim,
an engine we did not write) against our masters: `python harness/cosim.py --engine libcosim`,
on a TOML system and on an SSP package; and its pieces that run no FMU.  The command runs in
this process (conftest.cosim_in_process); libcosim's Ctrl-C is tests/test_cosim_cli.py's."""
import os

import numpy as np
import pytest

from conftest import (ROOT, SSP_SETTINGS, cosim_in_process, fake_fmu, read_metrics,
                      read_results)
from harness.core.errors import CosimError
from harness.core.system import System
from harness.engines import libcosim

H = 1e-3
STATES = [f"plant.x{i}" for i in (1, 2, 3)] + [f"controller.x{i}d" for i in (1, 2, 3)]


def cosim(*args, fmus=None):
    return cosim_in_process("--no-plots", "--no-progress", *args, fmus=fmus)


def tracking_errors(cols):
    """plant x_i - controller x_id at each row: the tracking errors at one instant."""
    return np.stack([cols[f"plant.x{i}"] - cols[f"controller.x{i}d"] for i in (1, 2, 3)], 1)


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory, dist, paper_cosim):
    """The paper's 20 s loop at 1 ms: libcosim, and our Jacobi and Gauss-Seidel masters (the
    session's runs)."""
    out = tmp_path_factory.mktemp("libcosim")
    r = cosim("--engine", "libcosim", "--out", out, fmus=dist)
    assert r.returncode == 0, r.stderr[-3000:]
    runs = {"libcosim": (read_results(out), read_metrics(out))}
    for master in ("jacobi", "gauss-seidel"):
        runs[master] = (read_results(paper_cosim(master)), read_metrics(paper_cosim(master)))
    return runs


@pytest.mark.slow
def test_libcosim_writes_the_contract_files(paper_runs):
    cols, m = paper_runs["libcosim"]
    jacobi_cols, jacobi_metrics = paper_runs["jacobi"]
    assert (m["engine"], m["master"], m["steps"], m["rows"], m["ended"]) == (
        "libcosim", "libcosim-fixed-step", 20000, 20001, "completed")
    assert 0 < m["wall_s"] and set(m["rmse"]) == {"x1e", "x2e", "x3e"}
    assert list(cols) == list(jacobi_cols)            # the same columns, in the same order
    assert np.array_equal(cols["time"], jacobi_cols["time"])
    assert set(jacobi_metrics) <= set(m)


@pytest.mark.slow
def test_libcosim_is_our_jacobi_master_up_to_rounding(paper_runs):
    """libcosim's fixed-step algorithm steps every FMU from t with the outputs of t, then
    transfers: Jacobi, no further delay.  The only difference left is the time it passes to
    doStep, computed from integer nanoseconds (ours: k * h), a rounding-level change."""
    lc, _ = paper_runs["libcosim"]
    jac, _ = paper_runs["jacobi"]
    for name in STATES + ["controller.u1", "controller.u2"]:
        scale = np.abs(jac[name]).max()
        assert np.abs(lc[name] - jac[name]).max() <= 1e-9 * scale, name


@pytest.mark.slow
def test_libcosim_differs_from_gauss_seidel_by_the_coupling_alone(paper_runs):
    """Gauss-Seidel (controller first) steps the plant with u(t + h), Jacobi with u(t): each
    step the states part by about h |u(t + h) - u(t)|, which adds up over the transient, where
    u moves fast, to O(h) (x1 = integral of u1: h times the variation of u1, 3.4e-3), and
    fades once the loop tracks.  The bounds: 10 h over the run, 1e-4 after 10 s; and the gap is
    that of our own Jacobi master."""
    lc, _ = paper_runs["libcosim"]
    gs, _ = paper_runs["gauss-seidel"]
    jac, _ = paper_runs["jacobi"]
    late = gs["time"] >= 10.0
    for name in STATES:
        gap = np.abs(lc[name] - gs[name])
        assert gap.max() < 10 * H and gap[late].max() < 1e-4, (name, gap.max())
        ours = np.abs(jac[name] - gs[name]).max()
        rounding = 1e-9 * np.abs(gs[name]).max()        # as in the test above
        assert gap.max() == pytest.approx(ours, abs=rounding), name


@pytest.mark.slow
def test_libcosim_rmse_within_2_percent_and_late_errors_small(paper_runs):
    lc, m = paper_runs["libcosim"]
    e = tracking_errors(lc)
    rmse = np.sqrt(np.mean(e ** 2, axis=0))
    assert np.allclose(rmse, [m["rmse"][k] for k in ("x1e", "x2e", "x3e")], rtol=1e-12)
    for master in ("jacobi", "gauss-seidel"):
        ours = paper_runs[master][1]["rmse"]
        for i, key in enumerate(("x1e", "x2e", "x3e")):
            assert rmse[i] == pytest.approx(ours[key], rel=0.02), (master, key)
    assert np.abs(e[lc["time"] >= 10.0]).max() < 0.1


@pytest.mark.slow
def test_libcosim_observes_feedthrough_outputs_before_the_transfer(paper_runs):
    """What libcosim records for an output that depends directly on an input: the
    controller's e_i = x_i - x_id is sampled when its step ends, with the x it held during
    the step, x(t - h); our masters read it after setting x(t).  So its RMSE is taken from
    plant.x_i - controller.x_id."""
    lc, _ = paper_runs["libcosim"]
    gs, _ = paper_runs["gauss-seidel"]
    for i in (1, 2, 3):
        e, x, xd = lc[f"controller.e{i}"], lc[f"plant.x{i}"], lc[f"controller.x{i}d"]
        assert e[0] == x[0] - xd[0]
        assert np.array_equal(e[1:], x[:-1] - xd[1:])
        assert np.array_equal(gs[f"controller.e{i}"], gs[f"plant.x{i}"] - gs[f"controller.x{i}d"])


def test_libcosim_passes_a_feedthrough_fmu_on_one_step_late(tmp_path, dist):
    """libcosim reads outputs only after doStep and has no feedthrough order: an FMU whose
    output follows its input at once (the Sensor) hands the controller the plant's x of the
    previous point, a one-step delay our masters do not add (they propagate through it in
    feedthrough order).  Its measurement y(t) is x(t - h) under libcosim, x(t) under ours."""
    config = ROOT / "harness" / "configs" / "sensor_actuator.toml"
    runs = {}
    for engine, args in {"libcosim": ("--engine", "libcosim"),
                         "jacobi": ("--engine", "master", "--master", "jacobi")}.items():
        r = cosim(*args, "--config", config, "--stop", "0.1", "--out", tmp_path / engine)
        assert r.returncode == 0, r.stderr[-3000:]
        runs[engine] = read_results(tmp_path / engine)
    for i in (1, 2, 3):
        lc, jac = runs["libcosim"], runs["jacobi"]
        assert np.array_equal(lc[f"sensor.y{i}"][1:], lc[f"plant.x{i}"][:-1])
        assert np.array_equal(jac[f"sensor.y{i}"], jac[f"plant.x{i}"])


# ---- on an SSP package ---------------------------------------------------------------



def test_libcosim_engine_runs_an_ssp_and_set_reaches_it(exported, tmp_path, dist):
    a = cosim("--engine", "libcosim", "--config", exported, "--stop", "0.2",
              "--out", tmp_path / "ssp")
    b = cosim("--engine", "libcosim", "--stop", "0.2", *SSP_SETTINGS, "--set", "plant.x2_start=1",
              "--out", tmp_path / "toml")
    c = cosim("--engine", "libcosim", "--config", exported, "--stop", "0.2",
              "--set", "plant.x2_start=1", "--out", tmp_path / "ssp_set")
    assert a.returncode == b.returncode == c.returncode == 0, a.stderr + b.stderr + c.stderr
    ra, rb, rc = (read_results(tmp_path / d) for d in ("ssp", "toml", "ssp_set"))
    assert (ra["plant.x1"][0], ra["plant.x2"][0], rb["plant.x2"][0]) == (3.0, 0.5, 1.0)
    assert all(np.array_equal(rb[k], rc[k]) for k in rb)


@pytest.mark.slow
def test_libcosim_names_the_failing_fmu_and_keeps_the_rows(tmp_path, dist):
    """The printed surface of eq. 41 makes the controller diverge at about 7.5 s (as in
    test_cosim_cli.py): its FMU discards the step, libcosim stops there."""
    r = cosim("--engine", "libcosim", "--stop", "10", "--out", tmp_path,
              "--set", "controller.printed_surface=1")
    assert r.returncode == 1
    m = read_metrics(tmp_path)
    assert m["ended"].startswith("error: FMU controller: fmi2DoStep did not complete at t = ")
    assert 5.0 < m["last_time"] < 10.0 and str(m["last_time"])[:3] in m["ended"]
    cols = read_results(tmp_path)
    assert len(cols["time"]) == m["rows"] and cols["time"][-1] == m["last_time"]
    assert np.all(np.diff(cols["time"]) > 0)


# ---- what runs no FMU --------------------------------------------------------------------

@pytest.mark.parametrize("before", [None, "/somewhere/else"])
def test_private_tmpdir_points_tmpdir_at_the_folder_and_back(monkeypatch, tmp_path, before):
    if before is None:
        monkeypatch.delenv("TMPDIR", raising=False)
    else:
        monkeypatch.setenv("TMPDIR", before)
    with pytest.raises(RuntimeError, match="inside"):
        with libcosim.private_tmpdir(tmp_path):
            assert os.environ["TMPDIR"] == str(tmp_path)
            raise RuntimeError("inside")
    assert os.environ.get("TMPDIR") == before


def test_a_step_that_is_not_whole_nanoseconds_is_refused_before_libcosim_loads_it(tmp_path):
    fmu = fake_fmu(tmp_path / "A.fmu", [("y", "output", "Real", [])])
    system = System({"a": fmu}, [], ["a"])
    with pytest.raises(CosimError, match="step 2.5e-10 s is not a whole number of nanoseconds"):
        libcosim.LibcosimEngine(system, 1e-9, 2.5e-10)
    with pytest.raises(CosimError, match="whole number of steps"):
        libcosim.LibcosimEngine(system, 1.0, 0.3)
