"""What a run gives back: `Result`, the time and every recorded column as arrays, how the run
ended, its timings and the system it ran (the return value of ``harness.run``), and `RunStart`,
what observers are told before the first row (harness/core/observers.py)."""
from dataclasses import dataclass, field

import numpy as np

COMPLETED = "completed"


class RowBuffer:
    """The rows of a run as they come, in one array that grows as needed (doubling), so a
    run's memory follows the rows it has recorded, not the rows it may reach.

    Parameters
    ----------
    columns : sequence of str
        The ``fmu.variable`` name of each value of a row.
    capacity : int
        The rows room is made for at first.
    """

    def __init__(self, columns, capacity=1024):
        self.columns = tuple(columns)
        self._data = np.empty((max(int(capacity), 1), 1 + len(self.columns)))
        self.rows = 0

    def append(self, t, values):
        """One row: time `t` and the values of `columns`."""
        if self.rows == len(self._data):
            grown = np.empty((2 * len(self._data), self._data.shape[1]))
            grown[:self.rows] = self._data
            self._data = grown
        self._data[self.rows, 0] = t
        self._data[self.rows, 1:] = values
        self.rows += 1

    def arrays(self, rows=None):
        """(time, {column: values}) of the first `rows` rows (all by default), as views."""
        data = self._data[:self.rows if rows is None else rows]
        return data[:, 0], {c: data[:, i + 1] for i, c in enumerate(self.columns)}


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
    recorded : RowBuffer
        The rows recorded so far (a row is there before observers are told of it).
    not_recorded : tuple of str
        The outputs no row holds (String outputs: a row is numbers).
    """
    system: object
    engine: str
    algorithm: str
    columns: tuple
    stop: float
    step: float
    steps: int
    recorded: RowBuffer = field(default=None, repr=False, compare=False)
    not_recorded: tuple = ()

    def so_far(self, rows=None, ended="unfinished"):
        """A Result of the first `rows` rows recorded so far (all by default)."""
        time, columns = self.recorded.arrays(rows)
        return Result(time, columns, ended, self)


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
