"""harness/studies/catalog.py: the project's FMUs (names, where they are built, which are
controllers) and --controller, which swaps the one project controller of a system."""
import re
import zipfile
from pathlib import Path

import pytest

import build_fmu
from harness.core.config import PAPER_CONFIG, load_config
from harness.core.errors import CosimError
from harness.core.system import System
from harness.studies import catalog


def test_controllers_are_the_models_named_controller():
    assert catalog.controllers() == ["T3Controller", "SMCController", "MPCController",
                                     "T3FLCController"]
    assert set(catalog.controllers()) < set(build_fmu.FMUS.values())
    assert catalog.controllers(robot=True) == ["T3UnicycleController", "KanayamaController"]


def test_a_robot_system_swaps_only_for_a_robot_controller(tmp_path):
    system = load_config(catalog.CONFIGS / "diffdrive_circle.toml", tmp_path)
    assert catalog.controller_instance(system) == "controller"
    catalog.with_controller(system, "KanayamaController", tmp_path)
    assert system.fmus["controller"] == tmp_path / "KanayamaController.fmu"
    with pytest.raises(CosimError, match="not one of T3UnicycleController, KanayamaController"):
        catalog.with_controller(system, "SMCController", tmp_path)


def test_fmu_path_is_in_dist(tmp_path):
    assert catalog.fmu_path("Sensor", tmp_path) == tmp_path / "Sensor.fmu"
    assert catalog.fmu_path("Sensor") == catalog.DIST / "Sensor.fmu"


def test_with_controller_swaps_the_one_controller(tmp_path):
    system = load_config(PAPER_CONFIG, tmp_path)
    before = dict(system.fmus)
    assert catalog.controller_instance(system) == "controller"
    assert catalog.with_controller(system, "MPCController", tmp_path) is system
    assert system.fmus == {**before, "controller": tmp_path / "MPCController.fmu"}
    assert catalog.controller_instance(system) == "controller"     # still one


def test_an_unknown_model_is_refused(tmp_path):
    system = load_config(PAPER_CONFIG, tmp_path)
    with pytest.raises(CosimError, match=re.escape(
            "--controller 'PIDController': not one of T3Controller, SMCController, "
            "MPCController, T3FLCController")):
        catalog.with_controller(system, "PIDController", tmp_path)
    with pytest.raises(CosimError, match="not one of"):
        catalog.with_controller(system, "NWRPlant", tmp_path)      # a project FMU, no controller
    assert system.fmus["controller"] == tmp_path / "T3Controller.fmu"


@pytest.mark.parametrize("fmus, found", [
    ({"plant": Path("d/NWRPlant.fmu")}, "0: none"),
    ({"plant": Path("d/NWRPlant.fmu"), "mine": Path("d/MyController.fmu")}, "0: none"),
    ({"a": Path("d/T3Controller.fmu"), "b": Path("d/SMCController.fmu")}, "2: a, b"),
])
def test_a_system_without_exactly_one_project_controller_is_refused(fmus, found):
    system = System(fmus, [], list(fmus))
    with pytest.raises(CosimError, match="--controller: the system needs exactly one "
                                         "controller FMU of the project .* to replace; it has "
                                         + re.escape(found)):
        catalog.with_controller(system, "SMCController")


def test_build_project_fmus_leaves_other_files_alone(tmp_path, monkeypatch):
    built = []
    monkeypatch.setattr(build_fmu, "build_all", lambda *a, **k: built.append(a))
    catalog.build_project_fmus([tmp_path / "elsewhere" / "NWRPlant.fmu"], tmp_path / "dist")
    assert built == []
    catalog.build_project_fmus([tmp_path / "dist" / "NWRPlant.fmu"], tmp_path / "dist")
    assert built == [(tmp_path / "dist",)]


def test_a_failed_build_is_a_cosim_error_with_the_reason(tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise RuntimeError("NWRPlant.fmu fails validation")

    monkeypatch.setattr(build_fmu, "build_all", fail)
    with pytest.raises(CosimError, match=f"building the FMUs into {tmp_path} failed: "
                                         "NWRPlant.fmu fails validation"):
        catalog.ensure_built(tmp_path)


def current_fmu(path, digest=None):
    """A file that passes for the project's FMU built from these sources (its hash entry)."""
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr(build_fmu.HASH_ENTRY, digest or build_fmu.source_hash())
    return path


def no_build(*args, **kwargs):
    raise AssertionError("loading a system must build nothing")


def test_prepared_builds_nothing_and_names_the_command_for_missing_fmus(tmp_path, monkeypatch):
    monkeypatch.setattr(build_fmu, "build_all", no_build)
    with pytest.raises(CosimError) as raised:
        catalog.prepared(PAPER_CONFIG, "SMCController", tmp_path)
    assert str(raised.value) == (
        f"the project's FMUs in {tmp_path}: NWRPlant.fmu is missing, SMCController.fmu is "
        f"missing; build them with `t3nwr build --out {tmp_path}` (from a checkout: "
        f"`python build_fmu.py --out {tmp_path}`)")
    assert list(tmp_path.iterdir()) == []


def test_prepared_refuses_a_stale_fmu(tmp_path, monkeypatch):
    monkeypatch.setattr(build_fmu, "build_all", no_build)
    current_fmu(tmp_path / "NWRPlant.fmu")
    current_fmu(tmp_path / "T3Controller.fmu", "0" * 64)        # other sources
    with pytest.raises(CosimError, match=re.escape(
            f"FMUs in {tmp_path}: T3Controller.fmu is stale (built from other sources, or by "
            "another Python); build them with `t3nwr build")):
        catalog.prepared(PAPER_CONFIG, dist=tmp_path)


def test_prepared_takes_current_fmus_plain_or_standalone(tmp_path, monkeypatch):
    monkeypatch.setattr(build_fmu, "build_all", no_build)
    current_fmu(tmp_path / "NWRPlant.fmu")
    current_fmu(tmp_path / "SMCController.fmu", build_fmu.source_hash() + "-standalone")
    system = catalog.prepared(PAPER_CONFIG, "SMCController", tmp_path)
    assert system.fmus == {"plant": tmp_path / "NWRPlant.fmu",
                           "controller": tmp_path / "SMCController.fmu"}


def test_prepared_checks_the_files_that_are_not_the_projects(tmp_path):
    config = tmp_path / "other.toml"
    config.write_text('[fmus]\nplant = "theirs/Plant.fmu"\n')
    with pytest.raises(CosimError, match="FMU file not found: .*Plant.fmu"):
        catalog.prepared(config, dist=tmp_path)


def test_build_needed_builds_when_the_system_takes_the_projects_fmus(tmp_path, monkeypatch):
    built = []
    monkeypatch.setattr(build_fmu, "build_all", lambda *a, **k: built.append(a))
    catalog.build_needed(PAPER_CONFIG, "MPCController", tmp_path / "fmus")
    assert built == [(tmp_path / "fmus",)]
    other = tmp_path / "other.toml"
    other.write_text('[fmus]\nplant = "theirs/Plant.fmu"\n')
    catalog.build_needed(other, None, tmp_path / "fmus")
    assert built == [(tmp_path / "fmus",)]                       # nothing of ours: no build
