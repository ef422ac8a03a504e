"""A co-simulation system as data: which FMUs, how outputs wire to inputs, the Gauss-Seidel
order, per-FMU parameters, and which variables are tracked against which.

Systems are read from TOML files (harness/core/config.py) and SSP packages
(harness/core/ssp.py); nothing here loads or runs an FMU.
"""
from dataclasses import dataclass, field
from pathlib import Path

from harness.core.errors import CosimError
from harness.core.tracking import Tracked  # noqa: F401 -- part of a System


@dataclass(frozen=True)
class RobotView:
    """Which columns of a robot's system are its pose, its reference and its command: what
    the robot metrics and figures read (harness/studies/robot_figures.py).

    Attributes
    ----------
    pose : tuple of str
        The robot's x, y, theta columns, ``fmu.variable`` [m, m, rad].
    reference : tuple of str
        The reference's x, y, theta columns.
    command : tuple of str
        The commanded v, omega columns [m/s, rad/s].
    wheel_speeds : tuple of str or None
        The right and left wheel speed columns [rad/s], if the plant gives them.
    wheel_limit : str or None
        The ``fmu.parameter`` that limits each wheel's speed, if any.
    """
    pose: tuple
    reference: tuple
    command: tuple
    wheel_speeds: tuple | None = None
    wheel_limit: str | None = None

    def names(self):
        """Every ``fmu.variable`` it names."""
        return [*self.pose, *self.reference, *self.command, *(self.wheel_speeds or ()),
                *((self.wheel_limit,) if self.wheel_limit else ())]


@dataclass
class System:
    """The system a master runs.

    Attributes
    ----------
    fmus : dict of str to pathlib.Path
        Instance name -> FMU file.
    connections : list
        ``[((source FMU, output), (destination FMU, input)), ...]``.
    order : list of str
        The Gauss-Seidel order of the instance names.
    parameters : dict
        ``{(fmu, variable): value}``: parameters and start values set at initialisation.
    tracking : list of Tracked
        The tracked quantities, whose errors the result files and studies report.
    robot : RobotView or None
        For a wheeled robot's system: its pose, reference and command columns.
    experiment : tuple of float or None
        (stop, step) [s] the system is meant to run with, if it says.
    """
    fmus: dict
    connections: list
    order: list
    parameters: dict = field(default_factory=dict)
    tracking: list = field(default_factory=list)
    robot: RobotView | None = None
    experiment: tuple | None = None

    def missing_files(self):
        """The FMU files of the system that do not exist."""
        return [Path(path) for path in self.fmus.values() if not Path(path).is_file()]

    def check_files(self):
        """Raise CosimError naming the first FMU file that does not exist."""
        missing = self.missing_files()
        if missing:
            raise CosimError(f"FMU file not found: {missing[0]}")


def split_name(text, role):
    """'fmu.variable' -> (fmu, variable); CosimError naming `role` when it is not of that form."""
    fmu, dot, var = str(text).partition(".")
    if not dot or not fmu or not var:
        raise CosimError(f"{role}: {text!r} is not of the form fmu.variable")
    return fmu, var


def check_tracking(tracking, fmus, where):
    """Each tracked column names an FMU of the system, and each error name is used once."""
    seen = set()
    for t in tracking:
        if t.error in seen:
            raise CosimError(f"{where}: tracked error {t.error!r} is named twice")
        seen.add(t.error)
        for column in (t.actual, t.reference, t.measured):
            if column is None:
                continue
            fmu, _ = split_name(column, f"{where}, tracked {t.error}")
            if fmu not in fmus:
                raise CosimError(f"{where}, tracked {t.error}: no FMU {fmu!r} in "
                                 f"{column!r}; the system has {', '.join(fmus)}")


def check_robot(robot, fmus, where):
    """The robot view's columns name FMUs of the system, in the counts it needs."""
    if robot is None:
        return
    for key, count in (("pose", 3), ("reference", 3), ("command", 2), ("wheel_speeds", 2)):
        names = getattr(robot, key)
        if names is None:
            continue
        if len(names) != count:
            raise CosimError(f"{where}: robot {key} needs {count} fmu.variable names, "
                             f"not {len(names)}")
    for name in robot.names():
        fmu, _ = split_name(name, f"{where}, robot")
        if fmu not in fmus:
            raise CosimError(f"{where}: robot column {name!r} names no FMU of the system "
                             f"({', '.join(fmus)})")
