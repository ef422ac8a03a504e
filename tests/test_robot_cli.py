"""`python harness/cosim.py --config harness/configs/diffdrive_*.toml` as a robotics user runs
it: every engine (our master, libcosim, ecos, the exported SSP) on the same robot, the robot
metrics in metrics.json, its figures and the animation; and `t3nwr robot`'s
verdicts on rows.  The command runs in this process (conftest.cosim_in_process)."""
import json
import math

import pytest

from conftest import ROOT, cosim_in_process, csv_rows
from harness.studies import robot

CIRCLE = ROOT / "harness" / "configs" / "diffdrive_circle.toml"


def cosim(*args, fmus=None):
    return cosim_in_process(*map(str, args), fmus=fmus)


def late_errors(out, t_late=6.0):
    """The late position and heading errors computed here from results.csv, from t_late on
    (6 s: the second half of the 12 s runs here, the late window of a run shorter than
    20 s)."""
    rows = csv_rows((out / "results.csv").read_bytes())
    header, body = rows[0], [list(map(float, r)) for r in rows[1:]]
    col = {name: i for i, name in enumerate(header)}
    position = heading = 0.0
    for r in body:
        if r[0] >= t_late:
            dx, dy = r[col["plant.x"]] - r[col["trajectory.x_ref"]], \
                r[col["plant.y"]] - r[col["trajectory.y_ref"]]
            dth = r[col["plant.theta"]] - r[col["trajectory.theta_ref"]]
            position = max(position, math.hypot(dx, dy))
            heading = max(heading, abs(math.atan2(math.sin(dth), math.cos(dth))))
    return position, heading, len(body)


@pytest.fixture(scope="module")
def ours(tmp_path_factory, dist):
    out = tmp_path_factory.mktemp("ours")
    r = cosim("--config", str(CIRCLE), "--stop", "12", "--out", str(out), "--animate", fmus=dist)
    assert r.returncode == 0, r.stderr
    return out, r


@pytest.mark.slow
def test_a_robot_run_reports_its_late_errors_from_the_config_s_experiment(ours):
    out, r = ours
    m = json.loads((out / "metrics.json").read_text())
    assert (m["stop"], m["step"], m["steps"]) == (12.0, 0.01, 1200)     # the config's step
    position, heading, rows = late_errors(out)
    assert rows == 1201 and m["robot"]["t_late"] == 6.0
    assert m["robot"]["late_max_position_error"] == pytest.approx(position, rel=1e-9)
    assert m["robot"]["late_max_heading_error"] == pytest.approx(heading, rel=1e-9, abs=1e-15)
    assert position < 0.02 and heading < 0.02
    assert "max position error" in r.stdout and "paper" not in r.stdout


@pytest.mark.slow
def test_a_robot_run_draws_the_robot_s_pictures(ours):
    out, r = ours
    for name in ("path.png", "robot_errors.png", "commands.png", "robot.gif"):
        assert (out / name).stat().st_size > 10_000, name
        assert f"wrote {out / name}" in r.stdout
    assert not (out / "fig5_trajectories.png").exists()


@pytest.mark.parametrize("engine", ["libcosim", pytest.param("ecos", marks=pytest.mark.ecos)])
@pytest.mark.slow
def test_other_engines_run_the_robot_alike(ours, tmp_path, dist, engine):
    r = cosim("--config", str(CIRCLE), "--stop", "12", "--out", str(tmp_path), "--engine",
              engine, "--no-plots")
    assert r.returncode == 0, r.stderr
    mine, theirs = late_errors(ours[0]), late_errors(tmp_path)
    assert theirs[2] == mine[2]
    # their coupling is Jacobi (the plant steps on the command of the step before), ours is
    # Gauss-Seidel: both track to within a tenth of the target, not to the bit
    assert theirs[0] < 0.002 and theirs[1] < 0.002, theirs


@pytest.mark.slow
def test_the_exported_ssp_runs_as_the_config(ours, tmp_path, dist):
    ssp_path = tmp_path / "circle.ssp"
    r = cosim("--config", str(CIRCLE), "--export-ssp", str(ssp_path))
    assert r.returncode == 0, r.stderr
    r = cosim("--config", str(ssp_path), "--stop", "12", "--out", str(tmp_path / "run"),
              "--no-plots")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["step"] == 0.01 and "robot" in m     # the robot annotation came along
    assert late_errors(tmp_path / "run") == late_errors(ours[0])    # the same run, to the bit


def test_kanayama_is_swapped_in_and_a_chained_form_controller_is_refused(tmp_path, dist):
    r = cosim("--config", str(CIRCLE), "--stop", "11", "--out", str(tmp_path), "--no-plots",
              "--controller", "KanayamaController")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["fmus"]["controller"].endswith("KanayamaController.fmu")
    r = cosim("--config", str(CIRCLE), "--stop", "1", "--out", str(tmp_path / "no"),
              "--controller", "SMCController")
    assert r.returncode != 0 and "not one of T3UnicycleController, KanayamaController" in r.stderr


def test_the_reference_engine_refuses_a_robot_by_saying_why(tmp_path):
    r = cosim("--config", str(CIRCLE), "--engine", "reference", "--out", str(tmp_path))
    assert r.returncode != 0 and "run a robot's system on an FMU engine" in r.stderr


def row(shape, condition, position, heading=0.0, step=0.01, ended="completed",
        controller="T3UnicycleController", peak_v=1.0, peak_omega=1.0, settings=None):
    return {"controller": controller, "shape": shape, "condition": condition, "step": step,
            "ended": ended, "late_max_position_error": position,
            "late_max_heading_error": heading, "peak_v": peak_v, "peak_omega": peak_omega,
            "settings": settings or {}}


def test_the_robot_study_names_each_missed_target():
    rows = [row("circle", "nominal", 0.019, 0.019), row("lane", "slip and skid", 0.099),
            row("circle", "wheel limit", 5.0), row("lane", "nominal", 0.9, controller="Kanayama"
                                                   "Controller")]
    assert robot.missed_targets(rows) == []
    rows += [row("figure8", "nominal", 0.051, step=0.001), row("circle", "nominal", 0.0, 0.03),
             row("lane", "motor lag", 0.0, ended="error: x"),
             row("figure8", "slip and skid", 0.02), row("figure8", "slip and skid", 0.01,
                                                      controller="KanayamaController"),
             row("circle", "wheel limit, told", 0.0, peak_omega=4.7,
                 settings={"controller.max_turn_rate": 4.6}),
             row("circle", "motor lag", 0.0, peak_v=float("nan"))]
    assert robot.missed_targets(rows) == [
        "figure8, nominal, 0.001 s: position 0.051 > 0.05",
        "circle, nominal, 0.01 s: heading 0.03 > 0.02",
        "lane, motor lag, 0.01 s: error: x",
        "figure8, slip and skid, 0.01 s: position 0.02 > Kanayama's 0.01",
        "circle, wheel limit, told, 0.01 s: a command beyond its limits",
        "circle, motor lag, 0.01 s: a command beyond its limits"]
