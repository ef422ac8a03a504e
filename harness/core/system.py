"""A co-simulation system as data: which FMUs, how outputs wire to inputs, the Gauss-Seidel
order, per-FMU parameters, and which variables are tracked against which.

Systems are read from TOML files (harness/core/config.py) and SSP packages
(harness/core/ssp.py); nothing here loads or runs an FMU.
"""
from dataclasses import dataclass, field
from pathlib import Path

from harness.core.errors import CosimError
from harness.core.tracking import Tracked  # noqa: F401 -- part of a System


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
    """
    fmus: dict
    connections: list
    order: list
    parameters: dict = field(default_factory=dict)
    tracking: list = field(default_factory=list)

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
