"""harness/core/system.py: the System dataclass, fmu.variable names and the check of the
tracked quantities."""
import re
from pathlib import Path

import pytest

from harness.core.errors import CosimError
from harness.core.system import System, check_tracking, split_name
from harness.core.tracking import Tracked


def test_a_system_has_no_parameters_or_tracking_unless_given():
    a = System({"p": Path("P.fmu")}, [], ["p"])
    b = System({"p": Path("P.fmu")}, [], ["p"])
    assert a.parameters == {} and a.tracking == []
    a.parameters[("p", "k")] = 1.0
    assert b.parameters == {}                   # not one dict shared by every System


def test_missing_files_and_check_files(tmp_path):
    present = tmp_path / "Here.fmu"
    present.write_bytes(b"x")
    system = System({"a": present, "b": tmp_path / "Gone.fmu", "c": str(tmp_path / "No.fmu")},
                    [], ["a", "b", "c"])
    assert system.missing_files() == [tmp_path / "Gone.fmu", tmp_path / "No.fmu"]
    with pytest.raises(CosimError, match="FMU file not found: .*Gone.fmu"):
        system.check_files()
    System({"a": present}, [], ["a"]).check_files()


@pytest.mark.parametrize("text, expected", [("plant.x1", ("plant", "x1")),
                                            ("plant.a.b", ("plant", "a.b"))])
def test_split_name(text, expected):
    assert split_name(text, "role") == expected


@pytest.mark.parametrize("text", ["plantx1", ".x1", "plant.", "", "."])
def test_split_name_refuses_what_is_not_fmu_dot_variable(text):
    with pytest.raises(CosimError, match=re.escape(f"connection 3: {text!r} is not of the form "
                                                   "fmu.variable")):
        split_name(text, "connection 3")


FMUS = {"plant": Path("P.fmu"), "controller": Path("C.fmu")}


def test_check_tracking_accepts_columns_of_the_systems_fmus():
    check_tracking([Tracked("x1e", "plant.x1", "controller.x1d", "controller.e1"),
                    Tracked("x2e", "plant.x2", "controller.x2d")], FMUS, "config f")


@pytest.mark.parametrize("tracking, expected", [
    ([Tracked("x1e", "plant.x1", "controller.x1d"), Tracked("x1e", "plant.x2", "controller.x2d")],
     "config f: tracked error 'x1e' is named twice"),
    ([Tracked("x1e", "robot.x1", "controller.x1d")],
     "config f, tracked x1e: no FMU 'robot' in 'robot.x1'; the system has plant, controller"),
    ([Tracked("x1e", "plant.x1", "ctrl.x1d")], "no FMU 'ctrl' in 'ctrl.x1d'"),
    ([Tracked("x1e", "plant.x1", "controller.x1d", "sensor.e1")], "no FMU 'sensor'"),
    ([Tracked("x1e", "plantx1", "controller.x1d")],
     "config f, tracked x1e: 'plantx1' is not of the form fmu.variable"),
])
def test_check_tracking_names_the_problem(tracking, expected):
    with pytest.raises(CosimError, match=re.escape(expected)):
        check_tracking(tracking, FMUS, "config f")
