"""harness/engines/__init__.py: make_engine, the one interface over every engine; the engine
names the command line offers.  (Each engine's runs: the other files of tests/engines/.)"""
import pytest

from conftest import fake_fmu
from harness.core.config import PAPER_CONFIG, load_config
from harness.core.errors import CosimError
from harness.core.system import System
from harness.engines import ENGINES, FMU_ENGINES, make_engine
from harness.engines.ecos import EcosEngine
from harness.engines.reference import ReferenceEngine


def test_the_engines_and_those_that_run_fmus():
    assert ENGINES == ("master", "reference", "libcosim", "ecos")
    assert set(FMU_ENGINES) == set(ENGINES) - {"reference"}


def test_an_unknown_engine_is_refused_naming_the_choices(tmp_path):
    with pytest.raises(CosimError, match="unknown engine 'fmu'; choose from master, reference, "
                                         "libcosim, ecos"):
        make_engine("fmu", load_config(PAPER_CONFIG, tmp_path), 1.0, 1e-3)


@pytest.mark.parametrize("name", ENGINES)
def test_every_engine_refuses_a_bad_time_grid(name, tmp_path):
    fmu = fake_fmu(tmp_path / "A.fmu", [("y", "output", "Real", [])])
    with pytest.raises(CosimError, match="stop 0.0105 s is not a whole number of steps"):
        make_engine(name, System({"a": fmu}, [], ["a"]), 0.0105, 1e-3)


def test_the_old_name_of_our_master_gives_it_with_a_deprecation_warning(dist):
    system = System({"plant": dist / "NWRPlant.fmu"}, [], ["plant"])
    with pytest.warns(DeprecationWarning, match="engine 'fmpy' is now called 'master'"):
        engine = make_engine("fmpy", system, 0.01, 1e-3)
    try:
        assert engine.name == "master" and engine.columns == ["plant.x1", "plant.x2",
                                                               "plant.x3"]
    finally:
        engine.free()


def test_make_engine_gives_the_engine_named(tmp_path):
    reference = make_engine("reference", load_config(PAPER_CONFIG, tmp_path), 0.01, 1e-3)
    assert isinstance(reference, ReferenceEngine)
    assert (reference.name, reference.algorithm) == ("reference", "monolithic-rk4")
    fmu = fake_fmu(tmp_path / "A.fmu", [("y", "output", "Real", [])])
    ecos = make_engine("ecos", System({"a": fmu}, [], ["a"]), 0.01, 1e-3,
                       log_path=tmp_path / "ecos.log")
    assert isinstance(ecos, EcosEngine) and ecos.log_path == tmp_path / "ecos.log"
    assert (ecos.name, ecos.algorithm, ecos.columns) == ("ecos", "jacobi", ["a.y"])


def test_an_fmu_engine_names_a_file_that_is_not_an_fmu(tmp_path):
    (tmp_path / "NWRPlant.fmu").write_text("not a zip")
    system = System({"plant": tmp_path / "NWRPlant.fmu"}, [], ["plant"])
    for name in FMU_ENGINES:
        with pytest.raises(CosimError, match="FMU plant .* is not a valid FMU"):
            make_engine(name, system, 0.01, 1e-3)
