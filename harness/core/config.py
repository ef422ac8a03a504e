"""System files in TOML (harness/configs/paper.toml): FMUs, connections, Gauss-Seidel order,
parameters and tracked variables, read into a System.  An .ssp path is read by
harness/core/ssp.py instead.

    order = ["controller", "plant"]
    [fmus]
    plant = "NWRPlant.fmu"              # a bare name: looked up in dist/
    [[connections]]
    from = "plant.x1"
    to = "controller.x1"
    [parameters.plant]
    disturbance_scale = 2.0             # a number; text for a String or an Enumeration's item
    [[tracking]]
    error = "x1e"
    actual = "plant.x1"
    reference = "controller.x1d"
    measured = "controller.e1"          # optional: the controller's own measured error
    [experiment]                        # optional: what cosim.py runs without --stop/--step
    stop = 40.0
    step = 0.01
    [robot]                             # optional: a wheeled robot's columns (metrics, figures)
    pose = ["plant.x", "plant.y", "plant.theta"]
    reference = ["trajectory.x_ref", "trajectory.y_ref", "trajectory.theta_ref"]
    command = ["controller.v", "controller.omega"]
    wheel_speeds = ["plant.wheel_speed_right", "plant.wheel_speed_left"]    # optional
    wheel_limit = "plant.max_wheel_speed"                                   # optional

Reading a file builds and checks no FMU: the command line builds the project's own FMUs
(harness/studies/catalog.py) and an engine reports a file that is missing or not an FMU.
"""
import os
from pathlib import Path
import tomllib

from build_fmu import CHECKOUT, DIST

from harness.core import ssp
from harness.core.errors import CosimError
from harness.core.system import RobotView, System, check_robot, check_tracking, split_name
from harness.core.tracking import Tracked

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "harness" / "configs"
PAPER_CONFIG = CONFIGS / "paper.toml"
# DIST: where the project's FMUs are built and looked up unless a folder is named (the
# checkout's dist/, or an installed t3nwr's ./dist: build_fmu.default_out)
TRACKING_KEYS = {"error", "actual", "reference", "measured"}


def build_cache():
    """Where the harness keeps what it compiles for itself (the masters' loop in C): dist/ of
    the checkout in a checkout; for an installed t3nwr, whose site-packages is never written,
    the user's cache ($XDG_CACHE_HOME/t3nwr, else ~/.cache/t3nwr).  A cache, not the current
    folder: such a build depends on its C source alone, not on the Python, so one serves
    every environment and folder."""
    if CHECKOUT:
        return DIST
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "t3nwr"


def load_config(path=PAPER_CONFIG, dist=DIST):
    """The System of a TOML system file, or of an .ssp package.

    Parameters
    ----------
    path : str or pathlib.Path
        The system file.
    dist : str or pathlib.Path
        Where FMU file names without a folder are looked up (paths with a folder are relative
        to the system file).

    Raises
    ------
    CosimError
        For a file that cannot be read or says something that is not a system.
    """
    path = Path(path)
    if path.suffix.lower() == ".ssp":
        return ssp.load_ssp(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise CosimError(f"cannot read config {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CosimError(f"config {path} is not valid TOML: {exc}") from None
    if not isinstance(data.get("fmus"), dict) or not data["fmus"]:
        raise CosimError(f"config {path}: needs a [fmus] table naming at least one FMU")
    fmus = {name: resolve_fmu(str(file), path.parent, Path(dist))
            for name, file in data["fmus"].items()}
    connections = []
    for i, item in enumerate(data.get("connections", [])):
        role = f"config {path}, connection {i + 1}"
        if not isinstance(item, dict) or set(item) != {"from", "to"}:
            raise CosimError(f"{role}: needs exactly 'from' and 'to'")
        connections.append((split_name(item["from"], role), split_name(item["to"], role)))
    order = list(data.get("order", fmus))
    if sorted(order) != sorted(fmus):
        raise CosimError(f"config {path}: order {order} must list each FMU once: {list(fmus)}")
    parameters = {}
    for fmu, values in data.get("parameters", {}).items():
        if not isinstance(values, dict):
            raise CosimError(f"config {path}: [parameters.{fmu}] must be a table")
        for var, value in values.items():
            parameters[(fmu, var)] = parameter_value(value,
                                                     f"config {path}: parameter {fmu}.{var}")
    tracking = [tracked(item, f"config {path}, tracking {i + 1}")
                for i, item in enumerate(data.get("tracking", []))]
    check_tracking(tracking, fmus, f"config {path}")
    robot = robot_view(data.get("robot"), f"config {path}")
    check_robot(robot, fmus, f"config {path}")
    return System(fmus, connections, order, parameters, tracking, robot,
                  experiment(data.get("experiment"), f"config {path}"))


def robot_view(table, role):
    """A [robot] table as a RobotView (None without one)."""
    if table is None:
        return None
    keys = {"pose", "reference", "command", "wheel_speeds", "wheel_limit"}
    if not isinstance(table, dict) or not {"pose", "reference", "command"} <= set(table) \
            or not set(table) <= keys:
        raise CosimError(f"{role}: [robot] needs pose, reference and command (and optionally "
                         "wheel_speeds, wheel_limit), nothing else")
    lists = {}
    for key in ("pose", "reference", "command", "wheel_speeds"):
        if key in table:
            if not isinstance(table[key], list) or not all(isinstance(n, str) for n in table[key]):
                raise CosimError(f"{role}: robot {key} must be a list of fmu.variable names")
            lists[key] = tuple(table[key])
    limit = table.get("wheel_limit")
    if limit is not None and not isinstance(limit, str):
        raise CosimError(f"{role}: robot wheel_limit must be an fmu.parameter name")
    return RobotView(**lists, wheel_limit=limit)


def experiment(table, role):
    """An [experiment] table as (stop, step) (None without one)."""
    if table is None:
        return None
    if not isinstance(table, dict) or set(table) != {"stop", "step"}:
        raise CosimError(f"{role}: [experiment] needs exactly stop and step")
    stop, step = (number(table[k], f"{role}: experiment {k}") for k in ("stop", "step"))
    if not (stop > 0 and step > 0):
        raise CosimError(f"{role}: experiment stop and step must be > 0")
    return stop, step


def parameter_value(value, role):
    """A TOML parameter value as the masters set it: a number as a float (true/false as 1/0),
    text as it is (a String's value, or an Enumeration's item name).  Whether the variable's
    type takes it is checked when it is set."""
    if isinstance(value, str):
        return value
    return number(value, role)


def number(value, role):
    """A TOML parameter value as the float the masters set (true/false as 1/0)."""
    if isinstance(value, bool):
        return float(value)
    if not isinstance(value, (int, float)):
        raise CosimError(f"{role}: {value!r} is not a number")
    return float(value)


def tracked(item, role):
    """A [[tracking]] table as a Tracked."""
    if not isinstance(item, dict) or not {"error", "actual", "reference"} <= set(item) \
            or not set(item) <= TRACKING_KEYS:
        raise CosimError(f"{role}: needs 'error', 'actual' and 'reference' (and optionally "
                         "'measured'), nothing else")
    for key in ("actual", "reference", "measured"):
        if key in item:
            split_name(item[key], f"{role}, {key}")
    return Tracked(str(item["error"]), str(item["actual"]), str(item["reference"]),
                   str(item["measured"]) if "measured" in item else None)


def resolve_fmu(file, config_dir, dist):
    """A bare file name is looked up in dist, a path relative to the config file."""
    if "/" not in file and "\\" not in file:
        return dist / file
    return (config_dir / file).resolve()
