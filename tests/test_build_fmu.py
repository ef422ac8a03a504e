"""build_fmu.py: every FMU of the project built and validated, a current one not built again,
and what it adds to the model description pythonfmu writes."""
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import pytest

import build_fmu
from conftest import ROOT, build_log


@pytest.mark.slow
def test_build_skips_current_fmus_and_force_rebuilds(dist, tmp_path):
    """The first build is the session's (`dist`: `python build_fmu.py --out` into a new
    folder); a copy of it is not built again, and --force builds it all again."""
    def build(*extra):
        return subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out",
                               str(tmp_path / "dist"), *extra], capture_output=True, text=True,
                              timeout=300)
    n = len(build_fmu.FMUS)
    assert build_log(dist).read_text().count("built ") == n
    shutil.copytree(dist, tmp_path / "dist")
    stamp = (tmp_path / "dist" / "T3Controller.fmu").stat().st_mtime_ns
    second = build()
    assert second.returncode == 0 and second.stdout.count("up to date") == n, second.stderr
    assert (tmp_path / "dist" / "T3Controller.fmu").stat().st_mtime_ns == stamp
    assert build("--force").stdout.count("built ") == n


def test_every_fmu_script_is_in_fmu_src_and_every_model_named_once():
    assert all((build_fmu.SRC / script).is_file() for script in build_fmu.FMUS)
    models = list(build_fmu.FMUS.values())
    assert len(set(models)) == len(models) and "T3Controller" in models


def test_source_hash_is_stable_and_is_current_reads_it(tmp_path):
    digest = build_fmu.source_hash()
    assert digest == build_fmu.source_hash() and len(digest) == 64
    fmu = tmp_path / "X.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr(build_fmu.HASH_ENTRY, digest)
    assert build_fmu.is_current(fmu, digest)
    assert not build_fmu.is_current(fmu, "0" * 64)
    (tmp_path / "garbage.fmu").write_text("not a zip")
    assert not build_fmu.is_current(tmp_path / "garbage.fmu", digest)
    assert not build_fmu.is_current(tmp_path / "missing.fmu", digest)
    with zipfile.ZipFile(tmp_path / "nohash.fmu", "w") as zf:
        zf.writestr("modelDescription.xml", "<a/>")
    assert not build_fmu.is_current(tmp_path / "nohash.fmu", digest)


RAW = b"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g">
  <CoSimulation modelIdentifier="M"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="1" causality="parameter"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="z" valueReference="3" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="3"/><Unknown index="4"/></Outputs></ModelStructure>
</fmiModelDescription>"""


def test_complete_model_description_adds_units_dependencies_and_initial_unknowns():
    units = {"x": "1", "k": "1/s", "y": "s", "z": "1"}
    root = ET.fromstring(build_fmu.complete_model_description(RAW, units, {"y": ["x"], "z": []}))
    assert [c.tag for c in root][:2] == ["CoSimulation", "UnitDefinitions"]
    defined = {u.get("name"): u.find("BaseUnit") for u in root.find("UnitDefinitions")}
    assert sorted(defined) == ["1", "1/s", "s"] and defined["1"] is None
    assert defined["1/s"].attrib == {"s": "-1"}
    assert {v.get("name"): v.find("Real").get("unit") for v in root.find("ModelVariables")} \
        == units
    outputs = {u.get("index"): (u.get("dependencies"), u.get("dependenciesKind"))
               for u in root.find("ModelStructure/Outputs")}
    assert outputs == {"3": ("1", "dependent"), "4": ("", "")}
    assert [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")] == ["3", "4"]


def test_a_standalone_build_says_it_needs_no_execution_tool_and_an_unknown_model_is_named():
    xml = (b'<fmiModelDescription><CoSimulation modelIdentifier="M" needsExecutionTool="true"/>'
           b'<ModelVariables/><ModelStructure><Outputs/></ModelStructure></fmiModelDescription>')
    assert b'needsExecutionTool="false"' in build_fmu.complete_model_description(xml, {}, {},
                                                                                 True)
    assert b'needsExecutionTool="true"' in build_fmu.complete_model_description(xml, {}, {})
    with pytest.raises(ValueError, match="--model Nope: not one of T3Controller"):
        build_fmu.build_all("/nonexistent/never", models=["Nope"])
