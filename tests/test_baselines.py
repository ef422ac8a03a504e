"""The baseline controllers of Table 2 (SMC, MPC, T3-FLC): their mathematics in the package,
their FMUs under a master written in the tests (tests/fmu_child.py), and harness/compare.py."""
import json
import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description
from scipy.linalg import expm

from conftest import ROOT, run_child
from t3nwr.baselines import SMCController, SMCParams, T3FLCController
from t3nwr.model import Reference
from t3nwr.mpc import MPCController, MPCParams
from t3nwr.simulate import rk4_over, simulate_sampled

BASELINES = ["SMCController", "MPCController", "T3FLCController"]
INTERFACE_IO = {"input": {"x1", "x2", "x3"},
                "output": {"u1", "u2", "x1d", "x2d", "x3d", "e1", "e2", "e3"}}


@pytest.mark.parametrize("model", BASELINES)
def test_baseline_fmus_follow_the_interface(dist, model):
    md = read_model_description(str(dist / f"{model}.fmu"))
    by_name = {v.name: v for v in md.modelVariables}
    for causality, names in INTERFACE_IO.items():
        assert {n for n in names if by_name[n].causality == causality} == names
    index = {v.name: i for i, v in enumerate(md.modelVariables, start=1)}
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    # u is a zero-order hold: it changes at doStep only; e_i depends on x_i directly
    assert deps["u1"] == deps["u2"] == set()
    assert [deps[f"e{i}"] for i in (1, 2, 3)] == [{"x1"}, {"x2"}, {"x3"}]
    assert all(v.unit for v in md.modelVariables if v.type == "Real")
    assert "input_sample_lead" in index and "u1d_sine_amplitude" in index


@pytest.mark.parametrize("model", BASELINES)
@pytest.mark.parametrize("ordering, stop", [("jacobi", 20.0), ("plant-first", 12.0)])
def test_baseline_tracks_under_an_independent_master(dist, model, ordering, stop):
    r = run_child("loop", dist, ordering, stop, f"controller={model}")
    assert "failed_at" not in r, r
    assert max(r["late_max"]) < 0.2, r


def test_in_process_loop_is_the_fmu_loop(dist):
    """One piece of mathematics: simulate_sampled is the FMU loop under controller-first
    Gauss-Seidel, step for step."""
    from harness.core.config import load_config
    from harness.engines.master import simulate_system

    system = load_config(dist=dist)
    system.fmus["controller"] = dist / "SMCController.fmu"
    t, cols, _ = simulate_system(system, "gauss-seidel", 2.0, 1e-3)
    direct = simulate_sampled(SMCController(), stop=2.0)
    for name in ("x1", "x2", "x3"):
        np.testing.assert_allclose(cols[f"plant.{name}"], direct.columns[name], rtol=0, atol=1e-9)
    # the u recorded at t_k + h is the one held over [t_k, t_k + h], computed at t_k
    np.testing.assert_allclose(cols["controller.u2"][1:], direct.columns["u2"][:-1], atol=1e-9)


def test_mpc_discretisation_is_the_exact_one_for_frozen_a():
    mpc = MPCController(MPCParams(horizon=5))
    t, xd = 7.3, (9.0, 7.5, -300.0)
    blocks = mpc._blocks(t, xd)
    T = mpc.p.prediction_step
    x1, x2, u1, _ = mpc.ref.kinematics_ahead(t, xd[0], xd[1], (np.arange(5) + 0.5) * T)
    for j in range(5):
        fx1, fx2 = mpc.ref.model.grad(x1[j], x2[j])
        a = np.zeros((4, 4))
        a[2, :2], a[3, 2] = (fx1, fx2 + u1[j]), 1.0
        b = np.array([[1, 0], [0, 1], [x2[j], 0], [0, 0]], float)
        m = expm(np.block([[a, b], [np.zeros((2, 6))]]) * T)
        np.testing.assert_allclose(-blocks[j][:, :4], m[:4, :4], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(-blocks[j][:, 8:], m[:4, 4:], rtol=1e-9, atol=1e-15)


def test_mpc_keeps_its_input_bounds_and_solves():
    """Bounds tighter than the nominal run's peak |u| bind, and are kept; every QP solves."""
    law = MPCController(MPCParams(u1_limit=1.2, u2_limit=1.5))
    r = simulate_sampled(law, stop=3.0)
    assert r.ok
    u1, u2 = np.abs(r.columns["u1"]), np.abs(r.columns["u2"])
    assert u1.max() <= 1.2 + 1e-12 and u2.max() <= 1.5 + 1e-12
    assert np.sum(u1 > 1.2 - 1e-6) > 10, "the bound must bind for the test to mean anything"
    z = law.initial_state((2.0, 0.0, 0.0))
    _, _, out = law.control(0.0, z, np.array([0.5, 0.5, 0.5]))
    assert out["qp_status"] == 1.0 and out["qp_iterations"] > 0


def test_smc_integral_removes_the_offset_a_plain_surface_leaves():
    """phi is unknown to the SMC: without the integral its x3e settles near phi / lambda."""
    plain = simulate_sampled(SMCController(SMCParams(surface_integral_gain=0.0)), stop=20.0)
    full = simulate_sampled(SMCController(), stop=20.0)
    assert plain.ok and full.ok
    assert full.max_abs_error() < 0.5 * plain.max_abs_error()


def test_t3flc_learning_reduces_the_error():
    """Learning lowers the x3 error the law leaves with its weights frozen at zero (by 13 %
    in RMSE and 19 % in late error at the defaults)."""
    from t3nwr.baselines import T3FLCParams

    frozen = simulate_sampled(T3FLCController(T3FLCParams(learning_rate=0.0)), stop=20.0)
    learning = simulate_sampled(T3FLCController(), stop=20.0)
    assert frozen.ok and learning.ok
    assert learning.rmse()["x3e"] < 0.9 * frozen.rmse()["x3e"]
    assert learning.max_abs_error() < 0.9 * frozen.max_abs_error()


def test_reference_with_a_sine_in_u1d_is_integrated_exactly_ahead():
    ref = Reference(u1_sine_amplitude=0.5, u1_sine_frequency=1.0)
    t, xd = 3.3, np.array([5.0, 3.0, -10.0])
    x1, x2, u1, u2 = ref.kinematics_ahead(t, xd[0], xd[1], np.array([0.5]))
    y = rk4_over(ref.derivatives, t, xd, 0.5, 1e-3)
    assert x1[0] == pytest.approx(y[0], abs=1e-10) and x2[0] == pytest.approx(y[1], abs=1e-10)
    (u1d, du1d, _), _ = ref.inputs(t + 0.5)
    assert u1[0] == pytest.approx(u1d)
    h = 1e-6
    numeric = (ref.inputs(t + h)[0][0] - ref.inputs(t - h)[0][0]) / (2 * h)
    assert ref.inputs(t)[0][1] == pytest.approx(numeric, rel=1e-6)


def test_compare_writes_the_table_for_every_controller(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "harness" / "compare.py"), "--out",
                        str(tmp_path), "--stop", "2", "--repeats", "1", "--no-cases"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((tmp_path / "compare.json").read_text())
    names = {row["controller"] for row in summary["paper"]}
    assert names == {"T3Controller", *BASELINES}
    for row in summary["paper"]:
        assert row["ended"] == "completed"
        assert row["wall_s"] > 0 and row["controller_step_us"] > 0
    assert "1.0154" in r.stdout and "0.5014" in r.stdout      # the paper's rows beside ours
    assert (tmp_path / "compare.csv").read_text().count("\n") == 5
    assert (tmp_path / "compare_errors.png").stat().st_size > 10_000


def test_every_fmu_instantiates_again_in_one_process(dist):
    """pythonfmu 0.7 released a reference it did not own at fmi2Instantiate, which freed the
    globals of a script module like ours and crashed the second instantiation
    (docs/fmi-notes.md); every FMU must instantiate, step and free again and again."""
    import build_fmu

    models = list(build_fmu.FMUS.values())
    r = run_child("instances", dist, *models)
    assert sorted(r) == sorted(models)
    for model, runs in r.items():
        assert len(runs) == 5 and all(run[0] == 0 for run in runs), (model, runs)
        assert all(run == runs[0] for run in runs), (model, "instances must agree")
