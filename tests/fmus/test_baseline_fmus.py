"""The baseline controllers of Table 2 (SMC, MPC, T3-FLC): their FMUs under a master written in
the tests (tests/fmus/fmu_child.py) and under ours.  Their mathematics in the package is tested
in tests/mathematics/test_baselines_math.py and tests/mathematics/test_mpc.py, `t3nwr compare` in
tests/test_commands.py."""
import numpy as np
import pytest
from fmpy import read_model_description

from conftest import run_child
from t3nwr.baselines import SMCController
from t3nwr.simulate import simulate_sampled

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
@pytest.mark.slow
def test_baseline_tracks_under_an_independent_master(dist, model, ordering, stop):
    r = run_child("loop", dist, ordering, stop, f"controller={model}")
    assert "failed_at" not in r, r
    assert max(r["late_max"]) < 0.2, r


def test_in_process_loop_is_the_fmu_loop(dist):
    """One piece of mathematics: simulate_sampled is the FMU loop under controller-first
    Gauss-Seidel, step for step."""
    from harness.core.config import load_config
    from harness.engines.execution import run

    system = load_config(dist=dist)
    system.fmus["controller"] = dist / "SMCController.fmu"
    cols = run(system, "master", 2.0, 1e-3, echo=None).check().columns
    direct = simulate_sampled(SMCController(), stop=2.0)
    for name in ("x1", "x2", "x3"):
        np.testing.assert_allclose(cols[f"plant.{name}"], direct.columns[name], rtol=0, atol=1e-9)
    # the u recorded at t_k + h is the one held over [t_k, t_k + h], computed at t_k
    np.testing.assert_allclose(cols["controller.u2"][1:], direct.columns["u2"][:-1], atol=1e-9)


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
