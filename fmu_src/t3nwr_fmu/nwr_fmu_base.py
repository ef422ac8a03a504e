"""What the project's pythonfmu slaves share (no mathematics here: that is t3nwr's).

* Variables registered with a unit and a description; build_fmu.py writes the units into
  modelDescription.xml, which pythonfmu does not.
* Errors never escape into the FMI layer: an exception there ends the call with fmi2Error
  (fmi2Fatal under pythonfmu's own binary), so a bad parameter, input or step is logged at
  error level and do_step returns False (fmi2Discard) until the cause is fixed or the
  instance is reset (docs/interface.md).
* Under our loader, sets of inputs and gets of current outputs are answered in C from a value
  cache that the class keeps true (value_cache.py).
* FMU state covers every registered variable and the numpy arrays named in STATE_ARRAYS, as
  plain lists of floats: JSON-serialisable and restored bit for bit.
"""
import copy
import ctypes
import math
import sys

import numpy as np
from pythonfmu import (DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave,
                       Fmi2Variability, Real)
from pythonfmu.enums import Fmi2Status

from t3nwr.paper import STEP, STOP
from t3nwr_fmu.value_cache import INPUT, OUTPUT, ValueCache, loader_of

# pythonfmu 0.7's fmi2Instantiate (its win64 binary; our Linux loader does not) releases one
# reference to the slave module's globals that it does not own, once per process
# (docs/fmi-notes.md).  Unpaid, that frees the globals one release too early: at the second
# instantiation when no function holds them, or at interpreter exit, where the last holder
# then releases freed memory.  Each slave class takes, when it is defined, one reference that
# is never released, to pay for it.
def _pay_for_released_globals(module_globals):
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(module_globals))


_VARIABILITY = {Fmi2Causality.parameter: Fmi2Variability.fixed,
                Fmi2Causality.input: Fmi2Variability.continuous,
                Fmi2Causality.output: Fmi2Variability.continuous}


class NWRSlave(Fmi2Slave):
    """Base of the project's FMUs: time keeping, checks, logging and state."""

    default_experiment = DefaultExperiment(start_time=0.0, stop_time=STOP, step_size=STEP)
    author = "t3nwr project"
    license = "MIT"
    STATE_ARRAYS = ()          # names of numpy-array attributes that belong to the FMU state
    STATE_ATTRS = ()           # other attributes of the FMU state (copied deeply)
    # numpy floating-point errors raise inside advance(); False for a step in plain floats,
    # whose errors raise by themselves (and whose non-finite results advance() refuses)
    NUMPY_IN_STEP = True

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _pay_for_released_globals(vars(sys.modules[cls.__module__]))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.units = {}
        self.depends = {}      # output -> the inputs it depends on directly (ModelStructure)
        self.inputs = []
        self.active = {}       # fixed parameter -> the value in use since initialisation
        self.time = 0.0
        self.start_time = 0.0  # setupExperiment's
        self.fault = ""        # why the instance can not step; "" when it can
        self.initialised = False
        self.terminated = False
        self.rejected = {}     # fixed parameters set after initialisation: name -> value
        self._real_getters = self._real_setters = None     # {value reference: function}
        self._loader = loader_of(self.resources, self.modelName)    # None: no value cache
        self.value_cache = None         # attached at initialisation (value_cache.py)

    # --- variables -----------------------------------------------------------------------
    def add_real(self, name, causality, unit, description, getter=None, depends_on=()):
        """Register a Real; parameters are fixed (set before the run), inputs and outputs
        continuous.  Parameters and inputs need the attribute `name` to exist (its value is
        the start value); an output lists the inputs it depends on without delay."""
        initial = Fmi2Initial.calculated if causality == Fmi2Causality.output else None
        setter = self._fixed_setter(name) if causality == Fmi2Causality.parameter else None
        self.register_variable(Real(name, causality=causality, variability=_VARIABILITY[causality],
                                    initial=initial, description=description,
                                    getter=getter, setter=setter))
        self.units[name] = unit
        if causality == Fmi2Causality.input:
            self.inputs.append(name)
        if causality == Fmi2Causality.output:
            self.depends[name] = list(depends_on)

    # --- what every controller FMU has ---------------------------------------------------
    def add_controller_variables(self, x_start):
        """The reference's parameters, the internal step, the input sample lead and the
        measured inputs x1, x2, x3 (start values x_start)."""
        P = Fmi2Causality.parameter
        self.u1d_sine_amplitude, self.u1d_sine_frequency = 0.0, 1.0
        self.add_real("u1d_sine_amplitude", P, "1/s",
                      "amplitude A of a sine added to u1d = 1 - exp(-2 t) + A sin(w t) (0: the paper)")
        self.add_real("u1d_sine_frequency", P, "rad/s", "frequency w of the sine added to u1d")
        self.max_internal_step = 1e-3
        self.add_real("max_internal_step", P, "s", "largest RK4 substep inside a doStep")
        self.input_sample_lead = 0.0
        self.add_real("input_sample_lead", P, "1",
                      "when the x set before doStep(t, h) was measured: 0 at t, 1 at t + h")
        for i, name in enumerate(("x1", "x2", "x3")):
            setattr(self, name, x_start[i])
            self.add_real(name, Fmi2Causality.input, "1", f"measured plant state {name}")

    def controller_variables_problem(self):
        """'' or what is wrong with the step and sample-lead parameters."""
        for name in ("max_internal_step", "input_sample_lead"):
            if not math.isfinite(getattr(self, name)):
                return f"bad parameter: {name} = {getattr(self, name)!r} is not finite"
        if self.max_internal_step <= 0:
            return f"bad parameter: max_internal_step = {self.max_internal_step} must be > 0"
        if self.input_sample_lead not in (0.0, 1.0):
            return f"bad parameter: input_sample_lead = {self.input_sample_lead} must be 0 or 1"
        return ""

    def reference(self):
        """The reference of the parameters; raises ValueError naming a bad one."""
        from t3nwr.model import Reference

        a, w = self.u1d_sine_amplitude, self.u1d_sine_frequency
        if not math.isfinite(a):
            raise ValueError(f"parameter u1d_sine_amplitude = {a!r} is not finite")
        if not (math.isfinite(w) and w > 0):
            raise ValueError(f"parameter u1d_sine_frequency = {w!r} must be finite and > 0")
        return Reference(u1_sine_amplitude=a, u1_sine_frequency=w)

    def add_parameter(self, name, kind, description):
        """A fixed Boolean or Integer parameter (kind: pythonfmu's Boolean or Integer)."""
        self.register_variable(kind(name, causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed,
                                    description=description, setter=self._fixed_setter(name)))

    def _fixed_setter(self, name):
        """Fixed parameters change before exitInitializationMode only.  A later set is not
        applied: it is logged and the instance discards steps until the parameter is set back
        to the value in use, or reset (an exception here would fail the call)."""
        def setter(value):
            if not self.initialised:
                setattr(self, name, value)
                return
            if value == self.active[name]:
                self.rejected.pop(name, None)
            else:
                self.rejected[name] = value
                self.log_error(f"parameter {name} is fixed: set to {value!r} after "
                               f"initialisation, kept at {self.active[name]!r} (reset the "
                               "instance to change it)")
        return setter

    def settings(self):
        """The values of every parameter and input now: what a model built before
        initialisation is built from (outputs asked then follow them)."""
        return tuple(getattr(self, v.name) for v in self.vars.values()
                     if v.causality != Fmi2Causality.output)

    def step_size_problem(self):
        """'' or what is wrong with max_internal_step (every FMU that has one)."""
        value = self.max_internal_step
        if not (math.isfinite(value) and value > 0):
            return f"bad parameter: max_internal_step = {value!r} must be finite and > 0"
        return ""

    # --- FMI calls -------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if self.initialised:
            self.log_error("setupExperiment after initialisation ignored (reset first)")
            return
        self.time = self.start_time = float(start_time)

    def terminate(self):
        self.terminated = True

    def exit_initialization_mode(self):
        if self.value_cache is not None:    # a cache from before a restored pre-init state
            self.value_cache.read_inputs(self)
        if self.initialised:
            self.log_error("exitInitializationMode called again: ignored (reset first)")
            return
        self.initialised = True
        self.active = {v.name: getattr(self, v.name) for v in self.vars.values()
                       if v.causality == Fmi2Causality.parameter}
        self.fault = self.configure()
        if self.fault:
            self.log_error(self.fault)
        elif self._loader is not None:
            self._attach_value_cache()

    def _attach_value_cache(self):
        slots = []
        for vr, v in self.vars.items():
            if isinstance(v, Real) and v.causality == Fmi2Causality.input:
                slots.append((vr, v.name, INPUT))
            elif (isinstance(v, Real) and v.causality == Fmi2Causality.output
                  and not self.depends[v.name]):    # those that depend on inputs: Python's
                slots.append((vr, v.name, OUTPUT))
        if not slots:
            return
        cache = ValueCache(self._loader, slots)
        cache.write_inputs(self)
        cache.stepped(self.stepped_outputs(cache.stepped_vrs))     # valid from now on
        cache.attach()
        self.value_cache = cache

    def do_step(self, current_time, step_size):
        if self.value_cache is not None:
            self.value_cache.read_inputs(self)
        problem = (self.fault or self.step_problem(current_time, step_size)
                   or self.input_problem() or self.rejected_problem())
        if problem:
            self.log_error(problem, current_time)
            return False
        try:
            if self.NUMPY_IN_STEP:
                with np.errstate(over="raise", invalid="raise", divide="raise", under="ignore"):
                    problem = self.advance(current_time, step_size)
            else:
                problem = self.advance(current_time, step_size)
        except Exception as exc:        # noqa: BLE001 -- any escape would fail the call
            problem = f"step failed: {type(exc).__name__}: {exc}"
        if problem:
            self.log_error(f"step from t = {current_time:.6g} s with h = {step_size:.6g} s "
                           f"discarded: {problem}", current_time)
            return False
        self.time = self.time_after(current_time, step_size)
        cache = self.value_cache
        if cache is not None:               # outputs that only a step changes, at the new time
            cache.stepped(self.stepped_outputs(cache.stepped_vrs))
        return True

    def time_after(self, t, h):
        """The instance's time after a step of h from t: t + h (a subclass may round it to
        its masters' grid)."""
        return t + h

    def stepped_outputs(self, vrs):
        """The values of vrs, the outputs that depend on no input, in the order they were
        registered: what the value cache holds after a step (a subclass may know them
        faster)."""
        return self._get_reals(vrs)

    # --- get and set: a wrong value reference or type is logged, never raised ---------------
    def _guarded(self, what, function, vrs, *args, fill=None):
        try:
            return function(vrs, *args)
        except (TypeError, KeyError, ValueError) as exc:
            self.log_error(f"{what} refused: {exc}")
            return None if fill is None else [fill] * len(vrs)

    def get_real(self, vrs):
        if self.value_cache is not None:
            self.value_cache.read_inputs(self)
        return self._guarded("fmi2GetReal", self._get_reals, vrs, fill=math.nan)

    def _get_reals(self, vrs):
        """Fmi2Slave.get_real with the getters of the Reals looked up once: the master calls
        this every step.  A reference that is not a Real's goes the stock way, which raises
        the error that says so."""
        if self._real_getters is None:
            self._real_getters = {vr: v.getter for vr, v in self.vars.items() if isinstance(v, Real)}
        getters = self._real_getters
        try:
            return [float(getters[vr]()) for vr in vrs]
        except KeyError:
            return super().get_real(vrs)

    def get_integer(self, vrs):
        return self._guarded("fmi2GetInteger", super().get_integer, vrs, fill=0)

    def get_boolean(self, vrs):
        return self._guarded("fmi2GetBoolean", super().get_boolean, vrs, fill=False)

    def get_string(self, vrs):
        return self._guarded("fmi2GetString", super().get_string, vrs, fill="")

    def set_string(self, vrs, values):
        self._guarded("fmi2SetString", super().set_string, vrs, values)

    def set_real(self, vrs, values):
        cache = self.value_cache
        if cache is not None:
            cache.read_inputs(self)
        self._guarded("fmi2SetReal", self._set_reals, vrs, values)
        if cache is not None:
            cache.write_inputs(self)

    def _set_reals(self, vrs, values):
        """Fmi2Slave.set_real with the setters of the Reals looked up once."""
        if self._real_setters is None:
            self._real_setters = {vr: v.setter for vr, v in self.vars.items() if isinstance(v, Real)}
        if not self._real_setters.keys() >= set(vrs):
            return super().set_real(vrs, values)
        setters = self._real_setters
        for vr, value in zip(vrs, values):
            setters[vr](value)

    def set_integer(self, vrs, values):
        self._guarded("fmi2SetInteger", super().set_integer, vrs, values)

    def set_boolean(self, vrs, values):
        self._guarded("fmi2SetBoolean", super().set_boolean, vrs, values)

    # --- what subclasses provide -----------------------------------------------------------
    def configure(self):
        """Build the model from the parameters; return '' or what is wrong with them."""
        return ""

    def advance(self, t, h):
        """Integrate over [t, t + h]; commit only on success; return '' or the problem."""
        raise NotImplementedError

    # --- checks ----------------------------------------------------------------------------
    def step_problem(self, t, h):
        if not self.initialised:
            return "doStep called before exitInitializationMode"
        if self.terminated:
            return "doStep called after terminate (reset the instance to run again)"
        if not (math.isfinite(h) and h > 0):
            return f"bad communication step h = {h!r}: must be finite and > 0"
        if not math.isfinite(t) or abs(t - self.time) > 1e-9 * max(1.0, abs(t)) + 1e-6 * h:
            return (f"doStep at t = {t!r} s, but this instance is at t = {self.time!r} s "
                    "(steps must follow each other; use set FMU state to go back)")
        return ""

    def input_problem(self):
        for name in self.inputs:
            value = getattr(self, name)
            if not math.isfinite(value):
                return f"input {name} = {value!r} is not finite"
        return ""

    def rejected_problem(self):
        if self.rejected:
            return ("fixed parameters set after initialisation: " + ", ".join(
                f"{n} = {v!r} (in use: {self.active[n]!r})" for n, v in self.rejected.items()))
        return ""

    def log_error(self, message, t=None):
        when = self.time if t is None else t
        self.log(f"{self.modelName} '{self.instance_name}' at t = {when:.6g} s: {message}",
                 Fmi2Status.error)

    # --- FMU state -------------------------------------------------------------------------
    def _get_fmu_state(self):
        if self.value_cache is not None:
            self.value_cache.read_inputs(self)
        state = {var.name: getattr(self, var.name) for var in self.vars.values()
                 if var.causality != Fmi2Causality.output}
        for name in self.STATE_ARRAYS:       # None before the model is built
            value = getattr(self, name)
            state[name] = None if value is None else np.asarray(value, float).tolist()
        for name in self.STATE_ATTRS + ("active", "rejected"):
            state[name] = copy.deepcopy(getattr(self, name))
        state.update(time=self.time, fault=self.fault, initialised=self.initialised,
                     terminated=self.terminated)
        return state

    def _set_fmu_state(self, state):
        for name, value in state.items():
            if name in self.STATE_ARRAYS and value is not None:
                value = np.array(value, float)
            elif name in self.STATE_ATTRS + ("active", "rejected"):
                value = copy.deepcopy(value)
            setattr(self, name, value)
        self.state_restored()
        if self.value_cache is not None:
            self.value_cache.write_inputs(self)
            self.value_cache.all_stale()

    def state_restored(self):
        """Drop anything cached from the state before a set FMU state."""
