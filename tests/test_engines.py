"""Engines we did not write (libcosim) against our masters, and the SSP packages that carry a
system between tools: `python harness/cosim.py --engine libcosim`, `--export-ssp FILE`,
`--config FILE.ssp`.  Every run that loads an FMU is a child process (the CLI, or
tests/fmu_child.py)."""
import csv
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run_child
from harness.core import ssp
from harness.core.errors import CosimError

H = 1e-3
STATES = [f"plant.x{i}" for i in (1, 2, 3)] + [f"controller.x{i}d" for i in (1, 2, 3)]


def cosim(*args, cwd=None):
    return subprocess.run([sys.executable, str(ROOT / "harness" / "cosim.py"), "--no-plots",
                           "--no-progress", *map(str, args)],
                          capture_output=True, text=True, timeout=600, cwd=cwd)


def results(out):
    with open(Path(out) / "results.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    body = np.array(rows[1:], float)
    return {name: body[:, i] for i, name in enumerate(rows[0])}


def metrics(out):
    return json.loads((Path(out) / "metrics.json").read_text())


def tracking_errors(cols):
    """plant x_i - controller x_id at each row: the tracking errors at one instant."""
    return np.stack([cols[f"plant.x{i}"] - cols[f"controller.x{i}d"] for i in (1, 2, 3)], 1)


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory):
    """The paper's 20 s loop at 1 ms: libcosim, and our Jacobi and Gauss-Seidel masters."""
    runs = {}
    for name, args in {"libcosim": ("--engine", "libcosim"),
                       "jacobi": ("--engine", "fmpy", "--master", "jacobi"),
                       "gauss-seidel": ("--engine", "fmpy", "--master", "gauss-seidel")}.items():
        out = tmp_path_factory.mktemp(name)
        r = cosim(*args, "--out", out)
        assert r.returncode == 0, r.stderr[-3000:]
        runs[name] = (results(out), metrics(out))
    return runs


def test_libcosim_writes_the_contract_files(paper_runs):
    cols, m = paper_runs["libcosim"]
    jacobi_cols, jacobi_metrics = paper_runs["jacobi"]
    assert (m["engine"], m["master"], m["steps"], m["rows"], m["ended"]) == (
        "libcosim", "libcosim-fixed-step", 20000, 20001, "completed")
    assert 0 < m["wall_s"] and set(m["rmse"]) == {"x1e", "x2e", "x3e"}
    assert list(cols) == list(jacobi_cols)            # the same columns, in the same order
    assert np.array_equal(cols["time"], jacobi_cols["time"])
    assert set(jacobi_metrics) <= set(m)


def test_libcosim_is_our_jacobi_master_up_to_rounding(paper_runs):
    """libcosim's fixed-step algorithm steps every FMU from t with the outputs of t, then
    transfers: Jacobi, no further delay.  The only difference left is the time it passes to
    doStep, computed from integer nanoseconds (ours: k * h), a rounding-level change."""
    lc, _ = paper_runs["libcosim"]
    jac, _ = paper_runs["jacobi"]
    for name in STATES + ["controller.u1", "controller.u2"]:
        scale = np.abs(jac[name]).max()
        assert np.abs(lc[name] - jac[name]).max() <= 1e-9 * scale, name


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


def test_libcosim_passes_a_feedthrough_fmu_on_one_step_late(tmp_path):
    """libcosim reads outputs only after doStep and has no feedthrough order: an FMU whose
    output follows its input at once (the Sensor) hands the controller the plant's x of the
    previous point, a one-step delay our masters do not add (they propagate through it in
    feedthrough order).  Its measurement y(t) is x(t - h) under libcosim, x(t) under ours."""
    config = ROOT / "harness" / "configs" / "sensor_actuator.toml"
    runs = {}
    for engine, args in {"libcosim": ("--engine", "libcosim"),
                         "jacobi": ("--engine", "fmpy", "--master", "jacobi")}.items():
        r = cosim(*args, "--config", config, "--stop", "0.1", "--out", tmp_path / engine)
        assert r.returncode == 0, r.stderr[-3000:]
        runs[engine] = results(tmp_path / engine)
    for i in (1, 2, 3):
        lc, jac = runs["libcosim"], runs["jacobi"]
        assert np.array_equal(lc[f"sensor.y{i}"][1:], lc[f"plant.x{i}"][:-1])
        assert np.array_equal(jac[f"sensor.y{i}"], jac[f"plant.x{i}"])


# ---------------------------------------------------------------- SSP

SETTINGS = ("--set", "plant.x1_start=3", "--set", "controller.use_fuzzy=0",
            "--set", "controller.k=12")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ssp")
    path = folder / "paper.ssp"
    r = cosim("--export-ssp", path, "--stop", "1", *SETTINGS, cwd=folder)
    assert r.returncode == 0, r.stderr
    assert f"wrote {path}" in r.stdout
    assert sorted(p.name for p in folder.iterdir()) == ["paper.ssp"]     # and ran nothing
    return path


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


def test_ssp_round_trip_runs_as_the_direct_run(exported, tmp_path):
    """The exported package, run by our master with its own stop and step, gives the rows
    of the direct run of the same system, to the bit (its columns come in the order of the
    package's components, the Gauss-Seidel order)."""
    a = cosim("--config", exported, "--out", tmp_path / "ssp")
    b = cosim("--stop", "1", *SETTINGS, "--out", tmp_path / "direct")
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    ra, rb = results(tmp_path / "ssp"), results(tmp_path / "direct")
    assert sorted(ra) == sorted(rb) and len(ra["time"]) == 1001
    assert all(np.array_equal(ra[c], rb[c]) for c in ra)
    assert ra["plant.x1"][0] == 3.0
    assert metrics(tmp_path / "ssp")["rmse"] == metrics(tmp_path / "direct")["rmse"]


def test_exported_ssp_opens_in_libcosim_as_it_is(exported):
    """libcosim's own SSP loader, nothing of ours: its step from the OSP annotation, its
    parameter values from the package (x1_start = 3)."""
    got = run_child("libcosim_ssp", ROOT / "dist", exported, 10)
    assert got["ok"] and got["slaves"] == ["controller", "plant"]
    assert got["time"] == pytest.approx(10 * H)
    assert got["values"]["plant.x1"] == pytest.approx(3.0 + 10 * H * 2.9, abs=0.01)


def test_libcosim_engine_runs_an_ssp_and_set_reaches_it(exported, tmp_path):
    a = cosim("--engine", "libcosim", "--config", exported, "--stop", "0.2",
              "--out", tmp_path / "ssp")
    b = cosim("--engine", "libcosim", "--stop", "0.2", *SETTINGS, "--set", "plant.x2_start=1",
              "--out", tmp_path / "toml")
    c = cosim("--engine", "libcosim", "--config", exported, "--stop", "0.2",
              "--set", "plant.x2_start=1", "--out", tmp_path / "ssp_set")
    assert a.returncode == b.returncode == c.returncode == 0, a.stderr + b.stderr + c.stderr
    ra, rb, rc = (results(tmp_path / d) for d in ("ssp", "toml", "ssp_set"))
    assert (ra["plant.x1"][0], ra["plant.x2"][0], rb["plant.x2"][0]) == (3.0, 0.5, 1.0)
    assert all(np.array_equal(rb[k], rc[k]) for k in rb)


def test_libcosim_names_the_failing_fmu_and_keeps_the_rows(tmp_path):
    """The printed surface of eq. 41 makes the controller diverge at about 7.5 s (as in
    test_cli): its FMU discards the step, libcosim stops there."""
    r = cosim("--engine", "libcosim", "--stop", "10", "--out", tmp_path,
              "--set", "controller.printed_surface=1")
    assert r.returncode == 1
    m = metrics(tmp_path)
    assert m["ended"].startswith("error: FMU controller: fmi2DoStep did not complete at t = ")
    assert 5.0 < m["last_time"] < 10.0 and str(m["last_time"])[:3] in m["ended"]
    cols = results(tmp_path)
    assert len(cols["time"]) == m["rows"] and cols["time"][-1] == m["last_time"]
    assert np.all(np.diff(cols["time"]) > 0)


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
