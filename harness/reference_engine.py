"""The `reference` engine: the closed loop in one process (t3nwr.simulate), configured with
the same `fmu.variable` names as the FMU engines so that `--set` means the same thing."""
from dataclasses import fields, replace

from t3nwr.control import ControllerParams
from t3nwr.controller import T3Controller, InitialState
from t3nwr.model import ChainedModel, Plant, paper_plus_sine
from t3nwr.simulate import COLUMNS, PAPER_X0, simulate

PLANT_VARS = ("x1_start", "x2_start", "x3_start", "disturbance_scale", "f_linear",
              "f_coupling", "unmodelled_amplitude", "sine_amplitude", "sine_frequency",
              "sine_phase")
SINE_VARS = ("disturbance_scale", "sine_amplitude", "sine_frequency", "sine_phase")
INIT_VARS = ("u1_start", "u2_start", "eta_start", "x1d_start", "x2d_start", "x3d_start")
CONTROLLER_PARAMS = tuple(f.name for f in fields(ControllerParams))


def column_names():
    """results.csv column of each simulate() column, named fmu.variable."""
    return [("plant." if c in ("x1", "x2", "x3") else "controller.") + c for c in COLUMNS]


def build(settings):
    """settings: {(fmu, var): float}.  Returns (controller, plant, x0, init) or raises
    ValueError naming the unknown variable or bad value."""
    plant_kw, x0 = {}, list(PAPER_X0)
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
    return T3Controller(params), plant, tuple(x0), init


def run(built, stop, step, on_row):
    """Run the closed loop for the (controller, plant, x0, init) that build() returned."""
    controller, plant, x0, init = built
    return simulate(controller, plant, x0=x0, init=init, stop=stop, step=step, on_row=on_row)
