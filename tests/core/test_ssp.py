"""harness/core/ssp.py: the SSP 1.0 packages that carry a system between tools.  Exported by
`python harness/cosim.py --export-ssp FILE` and run back by `--config FILE.ssp`, opened by
libcosim's own SSP loader (tests/fmus/fmu_child.py), packages edited by other tools and bad
ones; and, on FMU files that hold a model description only, the round trip of a System (its
tracked variables too) and the cache the FMUs of a package are extracted into."""
import hashlib
import os
import stat
import tempfile
import zipfile

import numpy as np
import pytest

from conftest import (SSP_SETTINGS, cosim_in_process, fake_fmu, read_metrics, read_results,
                      run_child)
from harness.core import ssp
from harness.core.errors import CosimError
from harness.core.system import RobotView, System
from harness.core.tracking import Tracked

H = 1e-3
STATES = [f"plant.x{i}" for i in (1, 2, 3)] + [f"controller.x{i}d" for i in (1, 2, 3)]


def cosim(*args, cwd=None):
    return cosim_in_process("--no-plots", "--no-progress", *args, cwd=cwd)




def test_export_writes_a_valid_ssp_1_0(exported):
    from lxml import etree
    import importlib.resources

    with zipfile.ZipFile(exported) as zf:
        names = set(zf.namelist())
        ssd = zf.read("SystemStructure.ssd")
    assert names == {"SystemStructure.ssd", "resources/NWRPlant.fmu",
                     "resources/T3Controller.fmu"}
    schemas = importlib.resources.files("pyssp_standard") / "resources"
    wrapper = "".join(f'<xs:import namespace="{ns}" schemaLocation="{schemas / name}"/>'
                      for ns, name in ((ssp.NS["ssd"], "SystemStructureDescription.xsd"),
                                       (ssp.NS["ssv"], "SystemStructureParameterValues.xsd")))
    schema = etree.XMLSchema(etree.fromstring(
        f'<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema">{wrapper}</xs:schema>'))
    doc = etree.fromstring(ssd)
    assert schema.validate(doc), schema.error_log
    ns = ssp.NS
    assert [c.get("name") for c in doc.iterfind(".//ssd:Component", ns)] == ["controller",
                                                                             "plant"]
    values = {(c.get("name"), p.get("name")): p[0].get("value")
              for c in doc.iterfind(".//ssd:Component", ns)
              for p in c.iterfind(".//ssv:Parameter", ns)}
    assert values == {("plant", "x1_start"): "3.0", ("controller", "use_fuzzy"): "false",
                      ("controller", "k"): "12.0"}
    assert len(doc.findall(".//ssd:Connection", ns)) == 5
    assert ssp.default_experiment(exported) == (1.0, 1e-3)


def test_ssp_round_trip_runs_as_the_direct_run(exported, tmp_path, dist):
    """The exported package, run by our master with its own stop and step, gives the rows
    of the direct run of the same system, to the bit (its columns come in the order of the
    package's components, the Gauss-Seidel order)."""
    a = cosim("--config", exported, "--out", tmp_path / "ssp")
    b = cosim("--stop", "1", *SSP_SETTINGS, "--out", tmp_path / "direct")
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    ra, rb = read_results(tmp_path / "ssp"), read_results(tmp_path / "direct")
    assert sorted(ra) == sorted(rb) and len(ra["time"]) == 1001
    assert all(np.array_equal(ra[c], rb[c]) for c in ra)
    assert ra["plant.x1"][0] == 3.0
    assert read_metrics(tmp_path / "ssp")["rmse"] == read_metrics(tmp_path / "direct")["rmse"]


def test_exported_ssp_opens_in_libcosim_as_it_is(exported, dist):
    """libcosim's own SSP loader, nothing of ours: its step from the OSP annotation, its
    parameter values from the package (x1_start = 3)."""
    got = run_child("libcosim_ssp", dist, exported, 10)
    assert got["ok"] and got["slaves"] == ["controller", "plant"]
    assert got["time"] == pytest.approx(10 * H)
    assert got["values"]["plant.x1"] == pytest.approx(3.0 + 10 * H * 2.9, abs=0.01)


def write_zip(path, entries):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    return path


def test_bad_ssp_input_is_refused_with_the_reason(tmp_path, exported):
    with zipfile.ZipFile(exported) as zf:
        entries = {n: zf.read(n) for n in zf.namelist()}
    ssd = entries["SystemStructure.ssd"].decode()
    transformed = ssd.replace(
        'endConnector="x1" />',
        'endConnector="x1"><ssc:LinearTransformation factor="2" /></ssd:Connection>', 1)
    cases = {
        tmp_path / "missing.ssp": "SSP file not found",
        write_zip(tmp_path / "empty.ssp", {}): "no SystemStructure.ssd",
        write_zip(tmp_path / "other.ssp", {"readme.txt": "hello"}): "no SystemStructure.ssd",
        write_zip(tmp_path / "xml.ssp", {"SystemStructure.ssd": "<a/>"}):
            "not an SSP system structure description",
        write_zip(tmp_path / "lt.ssp", {**entries, "SystemStructure.ssd": transformed}):
            "connection transformations are not supported",
    }
    (tmp_path / "plain.ssp").write_text("not a zip")
    cases[tmp_path / "plain.ssp"] = "not a zip archive"
    for path, expected in cases.items():
        with pytest.raises(CosimError, match=expected):
            ssp.load_ssp(path, cache=tmp_path / "cache")
    r = cosim("--config", tmp_path / "other.ssp", "--out", tmp_path / "o")
    assert r.returncode != 0 and "is not an SSP package" in r.stderr


def test_ssp_edited_in_another_tool_keeps_its_order_and_parameter_files(tmp_path, exported):
    """A tool that puts the plant first and moves the plant's values into an .ssv file with
    a prefix: the Gauss-Seidel order follows the elements, the values are read."""
    from lxml import etree

    ns = ssp.NS
    with zipfile.ZipFile(exported) as zf:
        entries = {n: zf.read(n) for n in zf.namelist()}
    doc = etree.fromstring(entries["SystemStructure.ssd"])
    elements = doc.find(".//ssd:Elements", ns)
    plant = elements.find("ssd:Component[@name='plant']", ns)
    elements.remove(plant)
    elements.insert(0, plant)
    bindings = plant.find("ssd:ParameterBindings", ns)
    plant.remove(bindings)
    binding = etree.SubElement(etree.SubElement(plant, f"{{{ns['ssd']}}}ParameterBindings"),
                               f"{{{ns['ssd']}}}ParameterBinding",
                               source="values/plant.ssv", prefix="robot.")
    assert binding is not None
    entries["values/plant.ssv"] = (
        f'<ssv:ParameterSet xmlns:ssv="{ns["ssv"]}" version="1.0" name="p"><ssv:Parameters>'
        '<ssv:Parameter name="robot.x1_start"><ssv:Real value="4"/></ssv:Parameter>'
        '<ssv:Parameter name="robot.disturbance_scale"><ssv:Integer value="2"/>'
        '</ssv:Parameter></ssv:Parameters></ssv:ParameterSet>')
    entries["SystemStructure.ssd"] = etree.tostring(doc, xml_declaration=True,
                                                    encoding="UTF-8")
    system = ssp.load_ssp(write_zip(tmp_path / "edited.ssp", entries), cache=tmp_path / "c")
    assert system.order == ["plant", "controller"]
    assert system.parameters == {("plant", "x1_start"): 4.0,
                                 ("plant", "disturbance_scale"): 2.0,
                                 ("controller", "use_fuzzy"): 0.0, ("controller", "k"): 12.0}
    assert all(path.is_file() for path in system.fmus.values())


# ---- on FMU files that hold a model description only ---------------------------------------

@pytest.fixture
def small(tmp_path):
    """A system of two fake FMUs, wired both ways, with parameters and tracked variables."""
    a = fake_fmu(tmp_path / "fmus" / "A.fmu", [
        ("u", "input", "Real"), ("k", "parameter", "Real"), ("n", "parameter", "Integer"),
        ("y", "output", "Real", []), ("m", "output", "Integer", [])])
    b = fake_fmu(tmp_path / "fmus" / "B.fmu", [("v", "input", "Real"),
                                               ("w", "output", "Real", ["v"])])
    return System({"b": b, "a": a}, [(("a", "y"), ("b", "v")), (("b", "w"), ("a", "u"))],
                  ["b", "a"], {("a", "k"): 2.0},
                  [Tracked("ye", "a.y", "b.w", "b.w"), Tracked("we", "b.w", "a.y")])


def test_round_trip_keeps_the_system_and_its_tracked_variables(small, tmp_path):
    path = ssp.export_ssp(small, {("a", "n"): 3}, tmp_path / "small.ssp", 2.0, 0.5)
    loaded = ssp.load_ssp(path, cache=tmp_path / "cache")
    assert loaded.tracking == small.tracking
    assert loaded.connections == small.connections and loaded.order == ["b", "a"]
    assert loaded.parameters == {("a", "k"): 2.0, ("a", "n"): 3.0}
    assert sorted(loaded.fmus) == ["a", "b"]
    for name in ("a", "b"):
        assert loaded.fmus[name].read_bytes() == small.fmus[name].read_bytes()
    assert ssp.default_experiment(path) == (2.0, 0.5)
    assert not (tmp_path / "small.ssp.tmp").exists()


def test_round_trip_keeps_a_robot_s_columns(small, tmp_path):
    small.robot = RobotView(("a.y", "b.w", "a.y"), ("b.w", "a.y", "b.w"), ("a.y", "b.w"),
                            ("b.w", "a.y"), "a.k")
    loaded = ssp.load_ssp(ssp.export_ssp(small, {}, tmp_path / "robot.ssp"),
                          cache=tmp_path / "cache")
    assert loaded.robot == small.robot
    assert loaded.tracking == small.tracking        # beside the tracking annotation
    small.robot = RobotView(("a.y", "b.w", "a.y"), ("b.w", "a.y", "b.w"), ("a.y", "b.w"))
    plain = ssp.load_ssp(ssp.export_ssp(small, {}, tmp_path / "plain_robot.ssp"),
                         cache=tmp_path / "cache")
    assert plain.robot == small.robot and plain.robot.wheel_speeds is None


def test_a_package_without_tracking_loads_with_none(small, tmp_path):
    small.tracking = []
    path = ssp.export_ssp(small, {}, tmp_path / "plain.ssp")
    with zipfile.ZipFile(path) as zf:
        assert ssp.TRACKING_ANNOTATION not in zf.read(ssp.SSD_NAME).decode()
    assert ssp.load_ssp(path, cache=tmp_path / "cache").tracking == []


def edited(path, old, new, to):
    """The package at `path` with `old` replaced by `new` in its SystemStructure.ssd."""
    with zipfile.ZipFile(path) as zf:
        entries = {n: zf.read(n) for n in zf.namelist()}
    text = entries[ssp.SSD_NAME].decode()
    assert old in text
    entries[ssp.SSD_NAME] = text.replace(old, new).encode()
    with zipfile.ZipFile(to, "w") as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    return to


@pytest.mark.parametrize("old, new, said", [
    ('reference="b.w" measured="b.w"', 'measured="b.w"',
     "a tracked variable needs error, actual and reference"),
    ('actual="a.y"', 'actual="c.y"', "tracked ye: no FMU 'c' in 'c.y'; the system has b, a"),
    ('error="we"', 'error="ye"', "tracked error 'ye' is named twice"),
])
def test_a_bad_tracking_annotation_is_refused_by_name(small, tmp_path, old, new, said):
    path = ssp.export_ssp(small, {}, tmp_path / "small.ssp")
    bad = edited(path, old, new, tmp_path / "bad.ssp")
    with pytest.raises(CosimError, match=said):
        ssp.load_ssp(bad, cache=tmp_path / "cache")


@pytest.mark.parametrize("settings, said", [
    ({("a", "y"): 1.0}, "setting a.y: FMU a has no parameter or input named 'y'"),
    ({("c", "k"): 1.0}, "setting c.k: no FMU 'c'; the system has b, a"),
    ({("a", "n"): 2.5}, "setting a.n: 2.5 is not a valid Integer"),
])
def test_export_refuses_a_setting_it_cannot_write(small, tmp_path, settings, said):
    with pytest.raises(CosimError, match=said):
        ssp.export_ssp(small, settings, tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()


@pytest.mark.parametrize("connection, said", [
    ((("a", "m"), ("b", "v")), "connection a.m -> b.v: type mismatch, Integer -> Real"),
    ((("a", "y"), ("b", "w")), "connection a.y -> b.w: FMU b has no input 'w'"),
    ((("a", "y"), ("c", "v")), "connection a.y -> c.v: no FMU 'c'"),
])
def test_export_refuses_a_connection_ssp_tools_would_not_run(small, tmp_path, connection, said):
    small.connections.append(connection)
    with pytest.raises(CosimError, match=said):
        ssp.export_ssp(small, {}, tmp_path / "x.ssp")


# ---- the FMU cache of packages -----------------------------------------------------------------

@pytest.fixture
def temp_dir(tmp_path, monkeypatch):
    """The temporary directory of tempfile (where the default cache goes) as a folder of the
    test's own."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def test_the_default_cache_is_created_private_to_this_user(small, tmp_path, temp_dir):
    path = ssp.export_ssp(small, {}, tmp_path / "small.ssp")
    old = os.umask(0)                      # mode 0700 does not come from the umask
    try:
        loaded = ssp.load_ssp(path)
    finally:
        os.umask(old)
    folder = temp_dir / f"t3nwr-ssp-{os.getuid()}"
    info = folder.lstat()
    assert stat.S_ISDIR(info.st_mode) and stat.S_IMODE(info.st_mode) == 0o700
    assert info.st_uid == os.getuid()
    data = small.fmus["a"].read_bytes()
    assert loaded.fmus["a"] == folder / hashlib.sha256(data).hexdigest() / "A.fmu"


def test_a_tampered_cached_fmu_is_written_again(small, tmp_path, temp_dir):
    path = ssp.export_ssp(small, {}, tmp_path / "small.ssp")
    cached = ssp.load_ssp(path).fmus["a"]
    cached.write_bytes(b"garbage, or another user's library")
    again = ssp.load_ssp(path).fmus["a"]
    assert again == cached
    assert again.read_bytes() == small.fmus["a"].read_bytes()
    assert [p.name for p in cached.parent.iterdir()] == ["A.fmu"]    # no temporary left
    untouched = again.stat().st_mtime_ns
    ssp.load_ssp(path)                              # intact: reused, not written again
    assert again.stat().st_mtime_ns == untouched


@pytest.mark.parametrize("mode", [0o755, 0o770, 0o701])
def test_a_cache_folder_others_can_use_is_refused(small, tmp_path, temp_dir, mode):
    path = ssp.export_ssp(small, {}, tmp_path / "small.ssp")
    folder = temp_dir / f"t3nwr-ssp-{os.getuid()}"
    folder.mkdir()
    folder.chmod(mode)
    with pytest.raises(CosimError, match=f"the FMU cache {folder} is not a folder private to "
                                         "this user"):
        ssp.load_ssp(path)


def test_a_cache_folder_of_another_owner_is_refused(small, tmp_path, temp_dir, monkeypatch):
    """The folder of the user the process says it is, made by someone else (here: by this
    process, which then claims another uid)."""
    path = ssp.export_ssp(small, {}, tmp_path / "small.ssp")
    other = os.getuid() + 4242
    folder = temp_dir / f"t3nwr-ssp-{other}"
    folder.mkdir(mode=0o700)
    monkeypatch.setattr(ssp.os, "getuid", lambda: other)
    with pytest.raises(CosimError, match="not a folder private to this user"):
        ssp.load_ssp(path)


def test_a_cache_folder_that_is_a_symlink_is_refused(small, tmp_path, temp_dir):
    path = ssp.export_ssp(small, {}, tmp_path / "small.ssp")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir(mode=0o700)
    (temp_dir / f"t3nwr-ssp-{os.getuid()}").symlink_to(elsewhere)
    with pytest.raises(CosimError, match="not a folder private to this user"):
        ssp.load_ssp(path)
    assert list(elsewhere.iterdir()) == []


def test_a_cache_given_is_used_as_it_is(small, tmp_path, temp_dir):
    path = ssp.export_ssp(small, {}, tmp_path / "small.ssp")
    given = tmp_path / "mine"
    loaded = ssp.load_ssp(path, cache=given)
    assert loaded.fmus["a"].parent.parent == given
    assert list(temp_dir.iterdir()) == []
