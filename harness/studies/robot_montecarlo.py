"""Monte Carlo robustness of the robot: every robot controller FMU on the same random robots
and trajectories, on Dask (harness/studies/cluster.py).  Command: ``t3nwr montecarlo
--robot`` (harness/studies/montecarlo.py).

Each sample draws, from its own seed, one of the robot study's trajectories
(harness/configs/diffdrive_<shape>.toml, harness/studies/robot.py) and a DiffDrivePlant
from these distributions (uniform unless said; the names are the plant's parameters):

===========================================  ===============================================
the trajectory (``shape``)                   one of circle, figure8, lane, equally likely
longitudinal slip (``slip``)                 U(0, 0.1)
lateral skid (``skid_amplitude``,            amplitude U(0, 0.05) m/s, frequency
``skid_frequency``)                          U(0.5, 2) rad/s
wheel limit (``max_wheel_speed``)            U(14, 40) rad/s: from the robot study's limit
                                             that binds to the plant's default
motor lag (``motor_time_constant``)          U(0, 0.05) s
initial pose (``x_start``, ``y_start``,      the config's start plus dx, dy U(-0.5, 0.5) m
``theta_start``)                             and dtheta U(-0.5, 0.5) rad
===========================================  ===============================================

The configs start the robot off the reference already (0.3 m ahead, 0.2 m to the left and
0.2 rad off its start): the drawn offset (dx, dy in the world frame) is added to the
config's start values, so the robot starts up to about 1.1 m and 0.7 rad off.  The
controllers keep their defaults (the proposed one is not told the wheel limit).

Every controller runs every sample: 40 s (the robot study's) at a communication step of
0.01 s, controller-first Gauss-Seidel on our master, or on the engine the cases are given
(harness/studies/engine_choice.py).  A run succeeds when it completes and its late position
error (harness/core/metrics.py's robot_metrics, from 10 s on; from stop / 2 in runs shorter
than 20 s, the project's one late window) stays below 0.1 m.  The report
(harness/studies/success_rates.py's, by :data:`MEASURE`) gives per controller the success rate
with its 95 % Wilson interval, quantiles of the late position and heading errors and of
their RMSEs, the successes per trajectory, and an ECDF plot of the late position error.
"""
from dataclasses import asdict, dataclass
from functools import cache

import numpy as np
from t3nwr.diffdrive import DiffDriveParams

from harness.core.config import load_config
from harness.core.errors import CosimError
from harness.core.metrics import robot_metrics
from harness.studies import engine_choice, success_rates
from harness.studies.catalog import case_system
from harness.studies.cluster import Case
from harness.studies.robot import ADMISSIBLE, SHAPES, STOP, WHEEL_LIMIT, config_path
from harness.studies.robot_figures import wheel_limit

STEP = 0.01                 # s: the communication step, the robot's 100 Hz
BOUND = ADMISSIBLE          # m: the late position error a run that succeeds stays below
PLANT_WHEEL_LIMIT = DiffDriveParams().max_wheel_speed     # rad/s: the plant's default, 40
AT_LIMIT = 0.01             # a wheel within 1 % of its limit counts as at it
START = ("x_start", "y_start", "theta_start")
MEASURE = success_rates.Measure(
    late="late_max_position_error", bound=BOUND,
    quantiles={key: key for key in ("late_max_position_error", "rmse_position",
                                    "late_max_heading_error", "rmse_heading")},
    label="late max position error [m]", title="Monte Carlo robustness of the robot")


@dataclass(frozen=True)
class Draw:
    """One sample's robot and trajectory.

    Parameters
    ----------
    shape : str
        The trajectory: the config harness/configs/diffdrive_<shape>.toml.
    slip : float
        The longitudinal slip ratio.
    skid_amplitude, skid_frequency : float
        The lateral skid velocity's amplitude [m/s] and frequency [rad/s].
    max_wheel_speed : float
        The wheels' limit [rad/s].
    motor_time_constant : float
        The first-order wheel lag [s].
    dx, dy, dtheta : float
        The offset of the initial pose from the config's start [m, m, rad].
    """

    shape: str
    slip: float
    skid_amplitude: float
    skid_frequency: float
    max_wheel_speed: float
    motor_time_constant: float
    dx: float
    dy: float
    dtheta: float

    def plant_settings(self, start):
        """{variable: value} of the plant: the drawn parameters, and the initial pose of
        `start` ({x_start, y_start, theta_start: the config's value}) plus the offset."""
        offset = dict(zip(START, (self.dx, self.dy, self.dtheta)))
        return {"slip": self.slip, "skid_amplitude": self.skid_amplitude,
                "skid_frequency": self.skid_frequency,
                "max_wheel_speed": self.max_wheel_speed,
                "motor_time_constant": self.motor_time_constant,
                **{name: start[name] + offset[name] for name in START}}


def draw(seed):
    """The Draw of one sample (`seed`: an int or a numpy SeedSequence)."""
    rng = np.random.default_rng(seed)
    return Draw(shape=SHAPES[int(rng.integers(len(SHAPES)))],
                slip=float(rng.uniform(0.0, 0.1)),
                skid_amplitude=float(rng.uniform(0.0, 0.05)),
                skid_frequency=float(rng.uniform(0.5, 2.0)),
                max_wheel_speed=float(rng.uniform(WHEEL_LIMIT, PLANT_WHEEL_LIMIT)),
                motor_time_constant=float(rng.uniform(0.0, 0.05)),
                dx=float(rng.uniform(-0.5, 0.5)), dy=float(rng.uniform(-0.5, 0.5)),
                dtheta=float(rng.uniform(-0.5, 0.5)))


@cache
def config_start(shape):
    """{x_start, y_start, theta_start: value} of a trajectory's config."""
    parameters = load_config(config_path(shape)).parameters
    return {name: parameters[("plant", name)] for name in START}


def cases(samples, seed, names, stop=STOP, step=STEP, engine=engine_choice.DEFAULT):
    """The study's cases: every controller in `names` on every sample's draw (sample i is
    drawn from the seed sequence of `seed`, its i-th child), on `engine`.  A case's params
    hold the draw and the plant's settings it makes, as [fmu, variable, value] lists."""
    draws = [draw(s) for s in np.random.SeedSequence(seed).spawn(samples)]
    return [Case(engine_choice.keyed(f"{name}/{i}", engine), engine_choice.with_engine({
                "controller": name, "sample": i, "shape": d.shape, "draw": asdict(d),
                "settings": [["plant", k, v]
                             for k, v in d.plant_settings(config_start(d.shape)).items()],
                "stop": stop, "step": step}, engine))
            for i, d in enumerate(draws) for name in names]


def systems(names):
    """The study's systems: each trajectory's config with each controller of `names`
    (nothing built)."""
    return (case_system(config_path(shape), name) for shape in SHAPES for name in names)


def run_sample(params):
    """One case (Case.params) -> its figures; runs on a worker, with the FMUs of
    catalog.fmu_folder()."""
    system = case_system(config_path(params["shape"]), params["controller"])
    settings = {(fmu, name): value for fmu, name, value in params["settings"]}
    try:
        result = engine_choice.completed_run(system, params, params["stop"], params["step"],
                                             settings)
    except CosimError as exc:       # the FMU's message, with its name and time
        return {"ended": f"error: {exc}", "success": False}
    metrics = robot_metrics(result)
    position = metrics["late_max_position_error"]
    return {"ended": "completed", "success": bool(position is not None and position < BOUND),
            **metrics, "wheels_at_limit": at_limit(result.columns, system, settings),
            "wall_s": result.wall_s}


def at_limit(columns, system, settings):
    """The fraction of rows with a wheel within AT_LIMIT of its limit (a lagging wheel nears
    its clipped command without reaching it)."""
    wheels = np.abs(np.stack([columns[n] for n in system.robot.wheel_speeds]))
    limit = wheel_limit(system, settings)
    return float(np.mean(np.any(wheels >= limit * (1 - AT_LIMIT), axis=0)))


def summarise(rows, names):
    """success_rates.summarise by MEASURE, and per controller ``by_shape``: {shape: {cases,
    successes}} of the cases that ran (status ok)."""
    out = success_rates.summarise(rows, names, MEASURE)
    for name in names:
        mine = [r for r in rows if r["params"]["controller"] == name]
        out[name]["by_shape"] = {
            shape: {"cases": sum(r["params"]["shape"] == shape for r in mine),
                    "successes": sum(r["params"]["shape"] == shape
                                     and bool(r["result"].get("success")) for r in mine)}
            for shape in SHAPES}
    return out


def table(summary):
    """The success table of a summary, in markdown: per controller the successes, the 95 %
    interval and the median late position error and RMSE(position)."""
    head = ("| controller | successes | 95 % interval | median late position error [m] | "
            "median RMSE position [m] | crashed / failed |")
    lines = [head, "| --- | --- | --- | --- | --- | --- |"]
    for name, s in summary.items():
        low, high = s["success_rate_95"]
        late_e = s["late_max_position_error_quantiles"].get("0.5", float("nan"))
        rmse = s["rmse_position_quantiles"].get("0.5", float("nan"))
        lines.append(f"| {name} | {s['successes']} of {s['cases']} | {low:.2f} to {high:.2f} "
                     f"| {late_e:.3g} | {rmse:.3g} | {s['crashed']} / {s['failed']} |")
    return "\n".join(lines)
