"""The reference engine: the paper's closed loop in one process (t3nwr.simulate: plant and
controller integrated together by RK4, continuous coupling), with no FMUs.

It runs the mathematics of NWRPlant.fmu and T3Controller.fmu, whatever FMUs the system
names, under their instance names `plant` and `controller` and with their variable names, so
that ``--set plant.x1_start=3`` and the system's tracked columns mean what they mean for the
FMU engines.  A variable the FMUs have and this engine does not is refused by name.
"""
from dataclasses import fields, replace

from t3nwr.control import ControllerParams
from t3nwr.controller import InitialState, T3Law
from t3nwr.model import ChainedModel, Plant, paper_plus_sine
from t3nwr.paper import PLANT_X0
from t3nwr.simulate import COLUMNS, simulate

from harness.core.errors import CosimError
from harness.core.experiment import steps_for

PLANT_VARS = ("x1_start", "x2_start", "x3_start", "disturbance_scale", "f_linear",
              "f_coupling", "unmodelled_amplitude", "sine_amplitude", "sine_frequency",
              "sine_phase")
SINE_VARS = ("disturbance_scale", "sine_amplitude", "sine_frequency", "sine_phase")
INIT_VARS = ("u1_start", "u2_start", "eta_start", "x1d_start", "x2d_start", "x3d_start")
CONTROLLER_PARAMS = tuple(f.name for f in fields(ControllerParams))
ALGORITHM = "monolithic-rk4"


def column_names():
    """The results.csv column of each simulate() column, named fmu.variable."""
    return [("plant." if c in ("x1", "x2", "x3") else "controller.") + c for c in COLUMNS]


def build(settings):
    """The loop of `settings` ({(fmu, var): float}): (controller, plant, x0, init).

    Raises
    ------
    ValueError
        Naming the unknown variable or the bad value.
    """
    plant_kw, x0 = {}, list(PLANT_X0)
    params, init = ControllerParams(), InitialState()
    xd = list(init.xd)
    for (fmu, var), value in settings.items():
        if fmu == "plant" and var in PLANT_VARS:
            if var.endswith("_start"):
                x0[int(var[1]) - 1] = value
            else:
                plant_kw[var] = value
        elif fmu == "controller" and var in CONTROLLER_PARAMS:
            kind = type(getattr(params, var))
            params = replace(params, **{var: kind(value)})
        elif fmu == "controller" and var in INIT_VARS:
            if var.startswith("x"):
                xd[int(var[1]) - 1] = value
            else:
                init = replace(init, **{var[:-6]: value})
        else:
            known = PLANT_VARS if fmu == "plant" else CONTROLLER_PARAMS + INIT_VARS
            raise ValueError(f"unknown variable {fmu}.{var}; {fmu} has: {', '.join(known)}"
                             if fmu in ("plant", "controller") else
                             f"unknown FMU {fmu!r} in {fmu}.{var}; the reference engine has "
                             "'plant' and 'controller'")
    init = replace(init, xd=tuple(xd))
    model = ChainedModel(linear=plant_kw.pop("f_linear", -1.0),
                         coupling=plant_kw.pop("f_coupling", 3.0))
    disturbance = paper_plus_sine(*(plant_kw.pop(v, 1.0 if v == "disturbance_scale" else 0.0)
                                    for v in SINE_VARS))
    plant = Plant(model=model, disturbance=disturbance, **plant_kw)
    return T3Law(params), plant, tuple(x0), init


class _Stopped(Exception):
    """Raised from on_row to end simulate() between rows when told to stop."""


class ReferenceEngine:
    """The in-process loop behind the engine interface (harness/engines/__init__.py).

    Parameters
    ----------
    system : harness.core.system.System
        Its parameters apply (by the FMUs' variable names); its FMUs are not run.  A robot's
        system (one with a `robot` view) is refused: its loop is not this one.
    stop, step : float
        Stop time and communication step [s].
    """
    name = "reference"
    algorithm = ALGORITHM

    def __init__(self, system, stop, step):
        if system.robot:
            raise CosimError("the reference engine runs the paper's chained-form loop in one "
                             "process; run a robot's system on an FMU engine (fmpy, libcosim, "
                             "ecos)")
        self.n = steps_for(stop, step)
        self.system, self.stop, self.step = system, stop, step
        self.columns = column_names()
        self.info = {}
        self.wall_s, self.interrupted = None, False
        self.built = None

    def initialise(self, settings):
        """Build the loop of the system's parameters and `settings`; CosimError for a variable
        it does not have."""
        try:
            self.built = build({**self.system.parameters, **settings})
        except ValueError as exc:
            raise CosimError(str(exc)) from None

    def run(self, on_row, progress=None, should_stop=None):
        """Integrate from 0 to stop, passing every row on; CosimError if it diverges."""
        controller, plant, x0, init = self.built
        ask = should_stop or (lambda: False)

        def each_row(t, values):
            on_row(t, values)
            k = int(round(t / self.step))
            if progress is not None:
                progress(k, self.n)
            if k < self.n and ask():        # between rows, never inside one
                raise _Stopped

        try:
            result = simulate(controller, plant, x0=x0, init=init, stop=self.stop,
                              step=self.step, on_row=each_row)
        except _Stopped:
            self.interrupted = True
            return None
        except ValueError as exc:
            raise CosimError(str(exc)) from None
        self.wall_s = result.wall_s
        if not result.ok:
            raise CosimError(result.message)
        return self.wall_s

    def free(self):
        """Nothing to free."""
