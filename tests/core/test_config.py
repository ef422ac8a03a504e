"""harness/core/config.py: TOML system files read into a System (FMUs, connections, order,
parameters, tracked variables), and every kind of bad file refused with a message naming the
problem.  No FMU is built or read here."""
import re
from pathlib import Path

import pytest

from harness.core.config import CONFIGS, PAPER_CONFIG, load_config, resolve_fmu
from harness.core.errors import CosimError
from harness.core.tracking import Tracked

GOOD = '''order = ["controller", "plant"]
[fmus]
plant = "NWRPlant.fmu"
controller = "sub/Mine.fmu"
[[connections]]
from = "plant.x1"
to = "controller.x1"
[[connections]]
from = "controller.u1"
to = "plant.u1"
[parameters.plant]
disturbance_scale = 2
x1_start = 3.5
[[tracking]]
error = "x1e"
actual = "plant.x1"
reference = "controller.x1d"
measured = "controller.e1"
[[tracking]]
error = "x2e"
actual = "plant.x2"
reference = "controller.x2d"
'''


def write(tmp_path, text, name="system.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_system_file_gives_the_system(tmp_path):
    system = load_config(write(tmp_path, GOOD), dist=tmp_path / "dist")
    assert system.fmus == {"plant": tmp_path / "dist" / "NWRPlant.fmu",
                           "controller": (tmp_path / "sub" / "Mine.fmu").resolve()}
    assert system.connections == [(("plant", "x1"), ("controller", "x1")),
                                  (("controller", "u1"), ("plant", "u1"))]
    assert system.order == ["controller", "plant"]
    assert system.parameters == {("plant", "disturbance_scale"): 2.0, ("plant", "x1_start"): 3.5}
    assert all(isinstance(v, float) for v in system.parameters.values())
    assert system.tracking == [Tracked("x1e", "plant.x1", "controller.x1d", "controller.e1"),
                               Tracked("x2e", "plant.x2", "controller.x2d", None)]


def test_the_robot_configs_say_their_experiment_and_robot_columns(tmp_path):
    system = load_config(CONFIGS / "diffdrive_lane.toml", tmp_path)
    assert system.experiment == (40.0, 0.01)
    assert system.robot.pose == ("plant.x", "plant.y", "plant.theta")
    assert system.robot.reference == ("trajectory.x_ref", "trajectory.y_ref",
                                      "trajectory.theta_ref")
    assert system.robot.command == ("controller.v", "controller.omega")
    assert system.robot.wheel_limit == "plant.max_wheel_speed"
    assert load_config(PAPER_CONFIG, tmp_path).robot is None
    assert load_config(PAPER_CONFIG, tmp_path).experiment is None


def test_without_order_connections_parameters_or_tracking(tmp_path):
    system = load_config(write(tmp_path, '[fmus]\nb = "B.fmu"\na = "A.fmu"\n'), tmp_path)
    assert system.order == ["b", "a"] and system.connections == []
    assert system.parameters == {} and system.tracking == []


@pytest.mark.parametrize("name", ["paper.toml", "sensor_actuator.toml"])
def test_the_projects_system_files_track_plant_minus_reference(name, tmp_path):
    system = load_config(CONFIGS / name, tmp_path)
    assert [(t.error, t.actual, t.reference, t.measured) for t in system.tracking] == [
        (f"x{i}e", f"plant.x{i}", f"controller.x{i}d", f"controller.e{i}") for i in (1, 2, 3)]
    assert system.fmus["plant"] == tmp_path / "NWRPlant.fmu"
    assert sorted(system.order) == sorted(system.fmus)
    assert PAPER_CONFIG == CONFIGS / "paper.toml"


def test_resolve_fmu_bare_names_in_dist_paths_beside_the_file(tmp_path):
    assert resolve_fmu("A.fmu", tmp_path / "cfg", tmp_path / "dist") == tmp_path / "dist" / "A.fmu"
    assert resolve_fmu("../x/A.fmu", tmp_path / "cfg", Path("/d")) == (tmp_path / "x" / "A.fmu")
    assert resolve_fmu("/abs/A.fmu", tmp_path, Path("/d")) == Path("/abs/A.fmu")


def replaced(old, new):
    assert old in GOOD
    return GOOD.replace(old, new)


BAD = {
    "no fmus table": ('order = []\n', "needs a [fmus] table naming at least one FMU"),
    "empty fmus table": ('[fmus]\n', "needs a [fmus] table naming at least one FMU"),
    "not TOML": ('[fmus\nplant = 1', "is not valid TOML"),
    "connection with a third key": (
        replaced('to = "controller.x1"\n', 'to = "controller.x1"\nvia = "sensor"\n'),
        "connection 1: needs exactly 'from' and 'to'"),
    "connection without to": (replaced('to = "plant.u1"\n', ''),
                              "connection 2: needs exactly 'from' and 'to'"),
    "connection not fmu.variable": (replaced('from = "plant.x1"', 'from = "plantx1"'),
                                    "connection 1: 'plantx1' is not of the form fmu.variable"),
    "order missing an FMU": (replaced('order = ["controller", "plant"]', 'order = ["plant"]'),
                             "order ['plant'] must list each FMU once: ['plant', 'controller']"),
    "order naming one twice": (
        replaced('order = ["controller", "plant"]', 'order = ["plant", "plant", "controller"]'),
        "must list each FMU once"),
    "order naming another": (
        replaced('order = ["controller", "plant"]', 'order = ["plant", "robot"]'),
        "must list each FMU once"),
    "parameters not a table": ('[fmus]\nplant = "P.fmu"\n[parameters]\nplant = 3\n',
                               "[parameters.plant] must be a table"),
    "tracking without reference": (replaced('reference = "controller.x2d"\n', ''),
                                   "tracking 2: needs 'error', 'actual' and 'reference'"),
    "tracking with another key": (
        replaced('reference = "controller.x2d"\n', 'reference = "controller.x2d"\nunit = "m"\n'),
        "tracking 2: needs 'error', 'actual' and 'reference' (and optionally 'measured'), "
        "nothing else"),
    "tracking not fmu.variable": (replaced('actual = "plant.x2"', 'actual = "x2"'),
                                  "tracking 2, actual: 'x2' is not of the form fmu.variable"),
    "tracking an unknown FMU": (
        replaced('measured = "controller.e1"', 'measured = "sensor.e1"'),
        "tracked x1e: no FMU 'sensor' in 'sensor.e1'; the system has plant, controller"),
    "tracking an error twice": (replaced('error = "x2e"', 'error = "x1e"'),
                                "tracked error 'x1e' is named twice"),
    "experiment without step": (GOOD + "[experiment]\nstop = 40\n",
                                "[experiment] needs exactly stop and step"),
    "experiment step not positive": (GOOD + "[experiment]\nstop = 40\nstep = 0\n",
                                     "experiment stop and step must be > 0"),
    "robot without command": (GOOD + '[robot]\npose = ["plant.x1", "plant.x2", "plant.x3"]\n'
                              'reference = ["controller.x1d", "controller.x2d", '
                              '"controller.x3d"]\n', "[robot] needs pose, reference and command"),
    "robot pose of two": (GOOD + '[robot]\npose = ["plant.x1", "plant.x2"]\n'
                          'reference = ["plant.x1", "plant.x2", "plant.x3"]\n'
                          'command = ["controller.u1", "controller.u2"]\n',
                          "robot pose needs 3 fmu.variable names, not 2"),
    "robot naming another FMU": (GOOD + '[robot]\npose = ["plant.x1", "plant.x2", "plant.x3"]\n'
                                 'reference = ["plant.x1", "plant.x2", "plant.x3"]\n'
                                 'command = ["robot.v", "controller.u2"]\n',
                                 "robot column 'robot.v' names no FMU of the system"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_system_file_is_refused_naming_the_problem(tmp_path, case):
    text, said = BAD[case]
    path = write(tmp_path, text)
    with pytest.raises(CosimError, match=re.escape(said)) as exc:
        load_config(path, tmp_path)
    assert str(exc.value).startswith(f"config {path}")


def test_a_missing_file_is_refused(tmp_path):
    with pytest.raises(CosimError, match="cannot read config .*nothing.toml: No such file"):
        load_config(tmp_path / "nothing.toml")


def test_an_ssp_path_is_read_as_a_package(tmp_path):
    with pytest.raises(CosimError, match="SSP file not found"):
        load_config(tmp_path / "system.SSP")


@pytest.mark.parametrize("value", ["[1, 2]", "{ v = 1 }"])
def test_a_parameter_value_that_is_not_a_number_is_refused_by_name(tmp_path, value):
    path = write(tmp_path, f'[fmus]\nplant = "P.fmu"\n[parameters.plant]\nx1_start = {value}\n')
    with pytest.raises(CosimError, match="plant.*x1_start"):
        load_config(path, tmp_path)


def test_a_text_parameter_value_is_kept_as_text(tmp_path):
    """A String's value, or an Enumeration's item name: the FMU's variable type decides when
    it is set (harness/core/fmu.py, typed_value)."""
    path = write(tmp_path, '[fmus]\nft = "F.fmu"\n[parameters.ft]\nString_input = "three"\n'
                           'Enumeration_input = "Option 2"\nk = 2\n')
    assert load_config(path, tmp_path).parameters == {
        ("ft", "String_input"): "three", ("ft", "Enumeration_input"): "Option 2",
        ("ft", "k"): 2.0}
