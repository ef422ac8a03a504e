"""What a run gives back: `Result`, the time and every recorded column as arrays, how the run
ended, its timings and the system it ran (the return value of ``harness.run``), and `RunStart`,
what observers are told before the first row (harness/core/observers.py)."""
from dataclasses import dataclass, field

import numpy as np

COMPLETED = "completed"


@dataclass(frozen=True)
class RunStart:
    """What a run is about to do, as its observers are told before the first row.

    Attributes
    ----------
    system : harness.core.system.System
        The system that runs.
    engine : str
        The engine's name (``master``, ``libcosim``, ``ecos``, ``reference``).
    algorithm : str
        Its coupling (``gauss-seidel``, ``jacobi``, ``monolithic-rk4``).
    columns : tuple of str
        The ``fmu.variable`` name of each value of a row.
    stop, step : float
        Stop time and communication step [s].
    steps : int
        The number of communication steps (rows: steps + 1).
    """
    system: object
    engine: str
    algorithm: str
    columns: tuple
    stop: float
    step: float
    steps: int


@dataclass
class Result:
    """One run: every row it recorded, as columns, and how it ended.

    Attributes
    ----------
    time : numpy.ndarray
        The communication points reached [s], from 0.
    columns : dict of str to numpy.ndarray
        Every recorded output by ``fmu.variable``, one value per row of `time`.
    ended : str
        ``"completed"``, ``"interrupted ..."`` (``should_stop`` said so) or ``"error: ..."``
        (the FMU, the FMI call and the simulated time).
    start : RunStart
        The system, engine, coupling, columns, stop and step of the run.
    wall_s : float
        The stepping loop's wall time alone [s] (no instantiation, no observer's time).
    step_us : dict of str to float
        Each FMU's mean ``fmi2DoStep`` time [us], where the engine measures it (our
        masters); empty otherwise.
    info : dict
        What the engine adds to metrics.json (its version, its native loop, ...).
    """
    time: np.ndarray
    columns: dict
    ended: str
    start: RunStart
    wall_s: float = float("nan")
    step_us: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def system(self):
        """The system that ran."""
        return self.start.system

    @property
    def completed(self):
        """Whether the run reached its stop time."""
        return self.ended == COMPLETED

    @property
    def rows(self):
        """The number of rows recorded."""
        return len(self.time)

    @property
    def steps(self):
        """The communication steps completed (rows - 1, 0 without rows)."""
        return max(self.rows - 1, 0)

    @property
    def last_time(self):
        """The time of the last row [s], None without rows."""
        return float(self.time[-1]) if self.rows else None

    def check(self):
        """This result, if the run completed; else raise CosimError saying how it ended."""
        if not self.completed:
            from harness.core.errors import CosimError
            raise CosimError(self.ended.removeprefix("error: "))
        return self

    def __getitem__(self, name):
        """The column `name` (``"time"`` or ``fmu.variable``)."""
        if name == "time":
            return self.time
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; the run recorded {', '.join(self.columns)}") \
                from None
