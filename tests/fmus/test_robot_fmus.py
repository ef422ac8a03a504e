"""The robot FMUs (Trajectory, T3UnicycleController, KanayamaController, DiffDrivePlant) as an
FMI importer sees them: their model descriptions, and the robot's loop run by a master
written in the tests on plain fmpy (tests/fmus/fmu_child.py, case robot_loop), whose errors
are computed there from the plant's pose and the trajectory's outputs."""
import math
import tomllib

import pytest
from fmpy import read_model_description

from conftest import ROOT, run_child

CONFIGS = ROOT / "harness" / "configs"
SHAPES = {"circle": 0, "figure8": 1, "lane": 2}
POSE_IN = {"x", "y", "theta"}
REFERENCE_IN = {"x_ref", "y_ref", "theta_ref", "v_ref", "omega_ref", "dv_ref", "domega_ref",
                "ddomega_ref"}
CONTROLLER_OUT = {"v", "omega", "e_along", "e_cross", "e_theta"}
# the targets after 10 s: (position [m], heading [rad] or None), nominal and slip/skid
TARGETS = {"circle": {"nominal": (0.02, 0.02), "slip": (0.05, None)},
           "figure8": {"nominal": (0.05, None), "slip": (0.1, None)},
           "lane": {"nominal": (0.05, None), "slip": (0.1, None)}}
SLIP = ("p.slip=0.05", "p.skid_amplitude=0.02")


def start(shape):
    """The plant's start parameters of the shape's config, as robot_loop settings."""
    data = tomllib.loads((CONFIGS / f"diffdrive_{shape}.toml").read_text())
    return [f"p.{k}={v!r}" for k, v in data["parameters"]["plant"].items()]


def loop(dist, controller, shape, *settings, stop=40.0, h=0.01):
    return run_child("robot_loop", dist, controller, stop, h, f"t.shape={SHAPES[shape]}",
                     *start(shape), *settings, timeout=600)


def by_name(dist, model):
    return {v.name: v for v in read_model_description(str(dist / f"{model}.fmu")).modelVariables}


@pytest.mark.parametrize("model", ["T3UnicycleController", "KanayamaController"])
def test_controllers_take_a_pose_and_a_reference_and_give_a_twist(dist, model):
    v = by_name(dist, model)
    assert {n for n, x in v.items() if x.causality == "input"} == POSE_IN | REFERENCE_IN
    assert {n for n, x in v.items() if x.causality == "output"} == CONTROLLER_OUT
    units = {"x": "m", "theta": "rad", "v_ref": "m/s", "dv_ref": "m/s2", "domega_ref": "rad/s2",
             "ddomega_ref": "rad/s3", "v": "m/s", "omega": "rad/s", "e_cross": "m"}
    assert {n: v[n].unit for n in units} == units
    md = read_model_description(str(dist / f"{model}.fmu"))
    de = md.defaultExperiment
    assert (float(de.stopTime), float(de.stepSize)) == (40.0, 0.01)


def test_the_proposed_controller_has_table_1_gains_and_the_transform_s_parameters(dist):
    v = by_name(dist, "T3UnicycleController")
    for name in ("k", "mu", "epsilon", "rho1", "rho2", "delta", "zeta", "a1", "b1",
                 "learning_rate", "min_channel_gain", "max_speed", "max_turn_rate",
                 "turn_in_place_above", "turn_in_place_until", "fuzzy_sets_per_input"):
        assert v[name].causality == "parameter", name
    assert float(v["rho1"].start) == 3.0 and float(v["delta"].start) == 5.0     # Table 1
    assert v["min_channel_gain"].unit == "m/s"


def test_plant_and_trajectory_variables(dist):
    plant = by_name(dist, "DiffDrivePlant")
    assert {n for n, x in plant.items() if x.causality == "input"} == {"v", "omega"}
    assert {"x", "y", "theta", "v_actual", "omega_actual"} <= \
        {n for n, x in plant.items() if x.causality == "output"}
    for name, unit in (("x_start", "m"), ("theta_start", "rad"), ("wheel_radius", "m"),
                       ("track_width", "m"), ("max_wheel_speed", "rad/s"),
                       ("motor_time_constant", "s"), ("slip", "1"), ("skid_amplitude", "m/s"),
                       ("skid_frequency", "rad/s")):
        assert (plant[name].causality, plant[name].unit) == ("parameter", unit), name
    traj = by_name(dist, "Trajectory")
    assert {n for n, x in traj.items() if x.causality == "output"} == REFERENCE_IN
    assert traj["shape"].type == "Integer"


@pytest.mark.parametrize("shape", SHAPES)
def test_configs_start_ahead_left_and_off_the_reference_s_start(shape):
    """0.3 m ahead, 0.2 m to the left, 0.2 rad off, as the reference starts (its start pose
    written here from the trajectory's definition)."""
    ref = {"circle": (2.0, 0.0, math.pi / 2), "figure8": (0.0, 0.0, math.pi / 4),
           "lane": (0.0, 0.0, math.atan2(0.5 * 2 * math.pi / 4 * 0.5, 0.5))}[shape]
    p = tomllib.loads((CONFIGS / f"diffdrive_{shape}.toml").read_text())["parameters"]["plant"]
    dx, dy = p["x_start"] - ref[0], p["y_start"] - ref[1]
    c, s = math.cos(ref[2]), math.sin(ref[2])
    assert (c * dx + s * dy, -s * dx + c * dy, p["theta_start"] - ref[2]) == \
        pytest.approx((0.3, 0.2, 0.2), abs=1e-12)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.slow
def test_the_proposed_controller_meets_the_nominal_targets(dist, shape):
    r = loop(dist, "T3UnicycleController", shape)
    position, heading = TARGETS[shape]["nominal"]
    assert r["finite"] and not r["refused"], r
    assert r["late_position"] <= position, r
    if heading is not None:
        assert r["late_heading"] <= heading, r


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.slow
def test_under_slip_and_skid_it_meets_the_targets_and_does_no_worse_than_kanayama(dist, shape):
    t3 = loop(dist, "T3UnicycleController", shape, *SLIP)
    kanayama = loop(dist, "KanayamaController", shape, *SLIP)
    assert t3["finite"] and kanayama["finite"]
    assert t3["late_position"] <= TARGETS[shape]["slip"][0], t3
    assert t3["late_position"] <= kanayama["late_position"], (t3, kanayama)


@pytest.mark.slow
def test_without_the_reference_s_derivatives_it_still_tracks_the_eight(dist):
    r = loop(dist, "T3UnicycleController", "figure8", "unlinked=1")
    assert r["finite"] and r["late_position"] <= 0.05, r


@pytest.mark.parametrize("model", ["T3UnicycleController", "KanayamaController"])
@pytest.mark.slow
def test_a_robot_facing_backwards_toward_a_reference_that_stops(dist, model):
    """theta off by pi at the start, and the reference stands still from 20 s on: the
    commands stay finite and within the twist limits, and the robot ends on the reference."""
    r = loop(dist, model, "figure8", "p.theta_start=" + repr(math.pi / 4 + math.pi),
             "t.stop_time=20")
    assert r["finite"] and not r["refused"], r
    if model == "T3UnicycleController":
        assert r["peak_v"] <= 2.0 + 1e-12 and r["peak_omega"] <= 40 / 3 + 1e-9, r
    assert r["late_position"] < 0.05, r


@pytest.mark.parametrize("model", ["T3UnicycleController", "KanayamaController"])
@pytest.mark.slow
def test_a_nan_input_is_refused_by_name_and_the_run_goes_on(dist, model):
    r = loop(dist, model, "circle", "nan_at=5", stop=15.0)
    assert r["refused"] == [[5.0, 2]], r          # fmi2Discard, once
    assert len(r["errors"]) == 1 and "input x = nan" in r["errors"][0], r["errors"]
    assert r["finite"] and r["late_position"] < 0.02, r


@pytest.mark.parametrize("model", ["T3UnicycleController", "KanayamaController"])
def test_a_saved_state_gives_the_same_commands_again(dist, model):
    r = run_child("robot_rollback", dist, model)
    assert r["same"] and r["changed"], r


def test_a_state_saved_while_the_robot_turns_in_place_gives_the_same_run_again(dist):
    """Facing away, saved at 0.3 s while it turns in place (v = 0), restored: the same
    commands, through the turn's end and the law's start from the weights it kept."""
    r = run_child("robot_rollback", dist, "T3UnicycleController", 3.4, 30)
    assert r == {"same": True, "changed": True, "turning_then": True, "law_after": True}


@pytest.mark.slow
def test_at_a_millisecond_step_the_circle_meets_its_nominal_targets(dist):
    r = loop(dist, "T3UnicycleController", "circle", stop=12.0, h=0.001)
    assert r["finite"] and r["late_position"] <= 0.02 and r["late_heading"] <= 0.02, r
