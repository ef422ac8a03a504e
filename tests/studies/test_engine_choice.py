"""harness/studies/engine_choice.py: the engine of a study's case, in its params and key
(left out on the master, so that old logs resume), which engine runs which system, the
commands' --engine refusing before they start, and one case of a study on every engine,
with the figures the engines agree to (docs/engines.md)."""
import json

import pytest

from harness.core.config import PAPER_CONFIG
from harness.core.errors import CosimError
from harness.studies import (ablations, compare, engine_choice, montecarlo, report, robot,
                             robot_montecarlo, robustness, runs, unseen_plants)
from harness.studies.catalog import SENSOR_ACTUATOR_CONFIG, case_system
from harness.studies.cluster import FMU_FOLDER_VARIABLE


# --- the engine in a case's params and key --------------------------------------------------
def test_a_case_on_the_master_is_keyed_as_before_and_others_name_their_engine():
    master = runs.case("T3Controller", "paper", {("plant", "f_linear"): -1.3})
    assert master.key == "T3Controller/paper" and "engine" not in master.params
    other = runs.case("T3Controller", "paper", {("plant", "f_linear"): -1.3}, engine="ecos")
    assert other.key == "T3Controller/paper@ecos"
    assert other.params == {**master.params, "engine": "ecos"}
    assert engine_choice.engine_of(master.params) == "master"
    assert engine_choice.engine_of(other.params) == "ecos"
    assert engine_choice.named(master.params) == {}
    assert engine_choice.named(other.params) == {"engine": "ecos"}


def test_every_study_keeps_its_keys_and_params_on_the_master():
    assert robustness.case("SMCController", "nominal", {}, 20.0).key == "SMCController/nominal"
    assert montecarlo.cases(1, 0, ["T3Controller"])[0].key == "T3Controller/0"
    assert robot_montecarlo.cases(1, 0, ["KanayamaController"])[0].key == "KanayamaController/0"
    job = robot.Case("KanayamaController", "lane", {}, 0.01)
    assert job.key() == "KanayamaController/lane/0.01/40.0/"
    assert job.params() == {"controller": "KanayamaController", "shape": "lane",
                            "settings": {}, "step": 0.01, "stop": 40.0}
    on_libcosim = robot.Case("KanayamaController", "lane", {}, 0.01, engine="libcosim")
    assert on_libcosim.key() == job.key() + "@libcosim"
    assert robot.Case(**on_libcosim.params()) == on_libcosim        # as a worker reads it
    for cases in (montecarlo.cases(2, 0, ["T3Controller"], engine="libcosim"),
                  robot_montecarlo.cases(2, 0, ["KanayamaController"], engine="ecos")):
        assert all(c.key.endswith("@" + c.params["engine"]) for c in cases)


def test_an_old_engine_name_is_the_new_one_with_a_note(capsys):
    assert engine_choice.chosen("fmpy") == "master"
    assert "--engine fmpy is now --engine master" in capsys.readouterr().err
    assert engine_choice.chosen("libcosim") == "libcosim"
    assert capsys.readouterr().err == ""


# --- which engine runs which system -----------------------------------------------------------
def test_the_reference_engine_runs_the_papers_loop_of_t3controller_alone():
    paper = case_system(PAPER_CONFIG, "T3Controller")
    assert engine_choice.refusal("reference", paper) is None
    smc = engine_choice.refusal("reference", case_system(PAPER_CONFIG, "SMCController"))
    assert "controller (SMCController)" in smc and "FMU engine" in smc
    sensor = engine_choice.refusal("reference",
                                   case_system(SENSOR_ACTUATOR_CONFIG, "T3Controller"))
    assert "sensor (Sensor)" in sensor and "actuator (Actuator)" in sensor
    robot_system = next(robot.systems(["T3UnicycleController"], ["circle"]))
    assert "robot" in engine_choice.refusal("reference", robot_system)
    assert "unknown engine 'newton'" in engine_choice.refusal("newton", paper)


def test_the_fmu_engines_run_every_system_of_the_studies():
    systems = [*robustness.systems(), *montecarlo.systems(["SMCController"]),
               *robot.systems(), *robot_montecarlo.systems(["KanayamaController"])]
    for engine in ("master", "libcosim", "ecos"):
        engine_choice.check(engine, systems)
    with pytest.raises(CosimError, match="--engine reference: the reference engine runs"):
        engine_choice.check("reference", systems)


@pytest.mark.parametrize("command, argv", [
    (robustness, []), (compare, ["--no-cases"]),
    (robot, []), (montecarlo, ["--samples", "1"]),
    (montecarlo, ["--robot", "--samples", "1"])])
def test_a_study_refuses_an_engine_that_cannot_run_its_systems_before_it_starts(
        tmp_path, capsys, command, argv):
    with pytest.raises(SystemExit) as stop:
        command.main([*argv, "--engine", "reference", "--out", str(tmp_path / "out")])
    assert stop.value.code == 2
    assert "--engine reference: the reference engine runs" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()                # nothing ran, nothing was written


def test_the_math_studies_run_on_fmu_engines_what_the_fmus_can_express():
    """The ablations and unseen plants are of the mathematics: on an FMU engine the variants
    that are FMU parameters run, and the one that is not is said before the start."""
    assert set(ablations.VARIANTS) - set(ablations.FMU_SETTINGS) == {
        "T3-FLS without reference prior (paper's f_hat)"}
    assert ablations.FMU_SETTINGS["without T3-FLS"] == {("controller", "use_fuzzy"): False}
    assert ablations.FMU_SETTINGS["proposed (defaults)"] == {}
    assert set(unseen_plants.FMU_SETTINGS) < set(unseen_plants.unseen_plants())


@pytest.mark.parametrize("command, left_out", [
    (ablations, "T3-FLS without reference prior (paper's f_hat)"),
    (unseen_plants, "3 sin(0.5 t) + 3 cos(0.3 t)")])
def test_a_math_study_on_an_fmu_engine_says_what_it_leaves_out_before_it_starts(
        tmp_path, monkeypatch, capsys, command, left_out):
    seen = {}

    def fake_table(run_case, names, first_column, out, study, where, engine, fmu_settings):
        seen.update(err=capsys.readouterr().err, names=list(names), engine=engine,
                    settings=fmu_settings)

    monkeypatch.setattr(report, "run_table", fake_table)
    monkeypatch.setattr(report, "ensure_built", lambda: None)
    assert command.main(["--engine", "libcosim", "--out", str(tmp_path)]) == 0
    assert seen["engine"] == "libcosim" and left_out in seen["names"]
    assert f"not run: {left_out}" in seen["err"] and left_out not in seen["settings"]
    assert command.main(["--out", str(tmp_path / "ref")]) == 0
    assert seen["engine"] == "reference" and seen["err"] == ""          # the default


# --- one case of a study on every engine -----------------------------------------------------
@pytest.fixture
def on_dist(dist, monkeypatch):
    """The study's cases on the session's FMUs."""
    monkeypatch.setenv(FMU_FOLDER_VARIABLE, str(dist))
    return dist


def paper_case(engine, master="gauss-seidel", stop=2.0):
    return runs.run_case(runs.case("T3Controller", "paper", {}, stop, master,
                                   engine=engine).params)


@pytest.mark.slow
def test_a_compare_case_gives_the_masters_figures_on_libcosim_ecos_and_the_reference(on_dist):
    """2 s of the paper's case: libcosim and ecos step as our Jacobi master does (libcosim to
    rounding, ecos to its CSV's six decimals), the reference engine's continuous coupling is
    our Gauss-Seidel master's to 2 % (docs/engines.md)."""
    jacobi, gauss_seidel = paper_case("master", "jacobi"), paper_case("master")
    got = {engine: paper_case(engine) for engine in ("libcosim", "ecos", "reference")}
    for engine, row in got.items():
        assert row["ended"] == "completed" and row["engine"] == engine, row
        assert row["controller_step_us"] is None          # only our master times the FMUs
        json.dumps(row)
    for key, value in jacobi["rmse"].items():
        assert got["libcosim"]["rmse"][key] == pytest.approx(value, rel=1e-9), key
        assert got["ecos"]["rmse"][key] == pytest.approx(value, rel=1e-5), key
        assert got["reference"]["rmse"][key] == pytest.approx(gauss_seidel["rmse"][key],
                                                              rel=0.02), key
    assert got["libcosim"]["late_max_abs_e"] == pytest.approx(jacobi["late_max_abs_e"],
                                                              rel=1e-9)
    assert got["reference"]["late_max_abs_e"] == pytest.approx(
        gauss_seidel["late_max_abs_e"], rel=0.05)
    # the engines differ: a test that compared a run with itself would pass too
    assert got["reference"]["rmse"] != gauss_seidel["rmse"]
    assert gauss_seidel["rmse"] != jacobi["rmse"]


@pytest.mark.slow
def test_a_failed_case_is_the_studys_error_row_on_another_engine(on_dist):
    row = runs.run_case(runs.case("T3Controller", "bad k", {("controller", "k"): -1.0}, 0.01,
                                  engine="libcosim").params)
    assert row["ended"].startswith("error: ") and row["tracks"] is False
    assert row["engine"] == "libcosim" and "rmse" not in row
