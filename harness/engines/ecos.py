"""The ecos engine: a system run by `ecos`, the native co-simulation program that the ecospy
package ships (no Python in the host: what a Modelica or Simulink tool is to our FMUs).

    python harness/cosim.py --engine ecos [--config FILE.toml] [--stop S] [--step H] [--set ...]

`EcosEngine` has the engine interface (harness/engines/__init__.py).  The system is written as
an SSP (harness/core/ssp.py) into a scratch folder, `ecos simulate` runs it there, and the CSV
it writes is read while it grows and passed on row by row: columns `fmu.variable`, the outputs
of every FMU in model-description order, as the fmpy engine has them.

What ecos does that matters here (its source, src/ecos/simulation.cpp and
algorithm/fixed_step_algorithm.cpp, and runs of it):
* Coupling: Jacobi.  Every FMU steps from t to t + h with the inputs set from the outputs at t
  (in parallel, on TBB threads), then all connections transfer.  No extrapolation, no delay
  beyond that: the scheme of our `--master jacobi`.  One difference: it transfers once per step,
  so an output that follows its FMU's input directly (Sensor, Actuator) reaches the next FMU one
  step late, where our master sets inputs in feedthrough order within the step.
* It ignores the status of fmi2DoStep and shows no FMU log message.  Our FMUs' loader tells
  both on stderr when T3NWR_FMU_LOG=1 (fmu_src/native/fmu_loader.c); this engine sets it, stops
  ecos at the first non-OK step and keeps the rows up to the start of that step.
* It stops one step short of its --stopTime: we ask for stop + h / 2.
* Its CSV has fixed six decimals (std::to_string) and a time column of six significant digits:
  values are kept to 1e-6, and time is taken as iterations * step.
* It passes the FMU's extracted path as the instance name; messages are mapped back to the
  SSP component names.
* Variable types: ecos takes Real, Integer, Boolean and String variables and ignores FMI 2.0
  Enumeration ones; it gets copies of such FMUs that declare them Integer (harness/core/ssp.py),
  so they are connected, set and logged as the Integers FMI 2.0 reads and writes them as.
  Its CSV holds the recorded outputs only (our CsvConfig names them): numbers, a Boolean as
  its text (`to_number`); String outputs are not recorded, as under every engine.
* wall_s: the stepping loop as ecos's own log times it (millisecond stamps), from "Simulation
  commencing" (after instantiation and initialisation) to "Wrote CSV data" (after the last
  step and fmi2Terminate).  It includes ecos writing its CSV rows, which our masters' wall_s
  leaves out.  ecos_process_s is the whole process: start-up, unzipping, Python start-up.
"""
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from datetime import datetime
from pathlib import Path

from harness.core.errors import CosimError
from harness.core.extras import MissingExtra, find
from harness.core.experiment import steps_for
from harness.core.fmu import read_description, recorded_outputs, unrecorded_outputs
from harness.core.ssp import export_ssp

COUPLING = "jacobi"
LOG_NAME = "ecos.log"
POLL_S = 0.2
FLUSH_WAIT_S = 5.0         # after a failed step: how long ecos may run on to write its rows
TBB_HINT = ("ecos needs the oneTBB runtime, Debian's package libtbb12: "
            "apt-get install -y libtbb12")
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
STAMP = re.compile(r"^\[(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d+)\]")
FMU_STATUS = re.compile(r"^t3nwr-fmu (.+?) fmi2DoStep\(t = ([^,]+), h = [^)]+\) returned (\w+)")
FMU_MESSAGE = re.compile(r"^t3nwr-fmu (.+?) \[(fmi2Error|fmi2Fatal|fmi2Warning)\] (.*)")
LOADER_ERROR = re.compile(r"^t3nwr FMU loader: (.+?): (.*)")


def ecos_program():
    """The `ecos` program inside the installed ecospy package (found without importing it:
    ecospy loads its native library at import)."""
    spec = find("ecospy", "engines", "the ecos engine")
    if not spec.submodule_search_locations:
        raise MissingExtra("the ecos engine", "ecospy", "engines")
    program = Path(list(spec.submodule_search_locations)[0]) / "binaries" / "ecos"
    if not program.is_file():
        raise CosimError(f"ecospy has no ecos program for this platform at {program}")
    return program


def ecospy_version():
    """The installed ecospy's version."""
    from importlib.metadata import version

    return version("ecospy")


def runnable_copy(program, folder):
    """ecospy's wheel installs ecos without the executable bit: run a copy that has it."""
    copy = Path(folder) / "ecos"
    shutil.copyfile(program, copy)
    copy.chmod(0o755)
    result = subprocess.run([str(copy), "--version"], capture_output=True, text=True, timeout=60)
    if result.returncode != 0:
        text = (result.stderr + result.stdout).strip()
        hint = f"\n{TBB_HINT}" if "libtbb" in text else ""
        raise CosimError(f"ecos does not start: {text}{hint}")
    return copy


def output_columns(system):
    """`fmu.variable` of every recorded output of every FMU, in model-description order (as
    our master's columns)."""
    return outputs_of(system, recorded_outputs)


def outputs_of(system, which):
    """`fmu.variable` of the outputs `which(md)` gives for each FMU of the system."""
    return [f"{fmu}.{v.name}" for fmu, path in system.fmus.items()
            for v in which(read_description(fmu, path))]


BOOLEAN_TEXT = {"true": 1.0, "false": 0.0}


def to_number(text):
    """A value of ecos's CSV as a float (a Boolean it writes as true/false as 1.0/0.0)."""
    return BOOLEAN_TEXT[text] if text in BOOLEAN_TEXT else float(text)


def ssp_facts(ssp_path):
    """(the names of the parameter sets in the SSP, {FMU file name in the SSP: component})."""
    sets, components = set(), {}
    with zipfile.ZipFile(ssp_path) as ssp:
        for entry in ssp.namelist():
            if not entry.endswith((".ssd", ".ssv")):
                continue
            root = ET.fromstring(ssp.read(entry))
            sets |= {e.get("name") for e in root.iter(f"{SSV}ParameterSet") if e.get("name")}
            for component in root.iter(f"{SSD}Component"):
                components[Path(component.get("source", "")).name] = component.get("name")
    return sorted(sets), components


def write_csv_config(path, columns):
    """The CsvConfig that makes ecos log only our columns (it logs everything otherwise)."""
    root = ET.Element("ecos:CsvConfig", {"xmlns:ecos": "urn:ecos:csv-config"})
    by_fmu = {}
    for column in columns:
        fmu, var = column.split(".", 1)
        by_fmu.setdefault(fmu, []).append(var)
    components = ET.SubElement(root, "ecos:components")
    for fmu, variables in by_fmu.items():
        component = ET.SubElement(components, "ecos:component", name=fmu)
        for var in variables:
            ET.SubElement(component, "ecos:variable", name=var)
    ET.ElementTree(root).write(path, encoding="UTF-8", xml_declaration=True)


class CsvTail:
    """Read ecos's CSV while it grows: whole lines only, as (iteration, {column: text})."""

    def __init__(self, folder):
        self.folder, self.file, self.header, self.partial = Path(folder), None, None, ""

    def rows(self):
        """The whole lines written since the last call."""
        if self.file is None:
            found = sorted(self.folder.glob("*.csv"))
            if not found:
                return []
            self.file = open(found[0], encoding="utf-8", errors="replace")
        text = self.partial + self.file.read()
        lines = text.split("\n")
        self.partial = lines.pop()          # an unfinished line waits for the next read
        out = []
        for line in lines:
            fields = [f.strip() for f in line.split(",")]
            if self.header is None:
                self.header = [re.sub(r"\[\w+\]$", "", f).replace("::", ".") for f in fields]
                continue
            if len(fields) == len(self.header):
                out.append((int(fields[0]), dict(zip(self.header, fields))))
        return out

    def close(self):
        """Close the CSV file."""
        if self.file is not None:
            self.file.close()


class LogWatch:
    """Read ecos's log while it grows: the failures of the first failed step (the FMUs step in
    parallel, so several can fail in it), the last FMU error message before each (by component),
    and the stamps of the stepping loop."""

    def __init__(self, path, components):
        self.path, self.components, self.offset = Path(path), components, 0
        self.failures = []                  # [(component, t, status, message)] at one t
        self.messages = {}                  # component -> last error-level message
        self.errors = []                    # ecos's own [error] lines
        self.started = self.finished = self.last_stamp = None

    def component(self, instance):
        """The SSP component of an ecos instance name (an FMU path)."""
        return self.components.get(Path(instance).name, instance)

    def read(self):
        """Scan the log's whole lines written since the last call."""
        with open(self.path, encoding="utf-8", errors="replace") as log:
            log.seek(self.offset)
            text = log.read()
        end = text.rfind("\n") + 1
        self.offset += len(text[:end].encode("utf-8"))
        for line in text[:end].splitlines():
            self.scan(line)

    def scan(self, line):
        """Take what one log line says: a stamp, an FMU message, a load error, a step status."""
        stamp = STAMP.match(line)
        if stamp:
            when = datetime.strptime(stamp.group(1), "%Y-%m-%d %H:%M:%S.%f").timestamp()
            self.last_stamp = when
            if "Simulation commencing" in line:
                self.started = when
            elif "Wrote CSV data" in line:
                self.finished = when
            elif "[error]" in line or "[critical]" in line:
                self.errors.append(line[stamp.end():].strip())
        message = FMU_MESSAGE.match(line)
        if message:         # ecos's instance name is the FMU's path: say the component's
            name = self.component(message.group(1))
            self.messages[name] = message.group(3).replace(message.group(1), name)
        failed = LOADER_ERROR.match(line)
        if failed:          # the FMU did not load: its instance is NULL
            self.fail(self.component(failed.group(1)), 0.0, "no instance", failed.group(2))
        status = FMU_STATUS.match(line)
        if status:
            name = self.component(status.group(1))
            self.fail(name, float(status.group(2)), status.group(3), self.messages.get(name))

    def fail(self, name, t, status, message):
        """Note a failed step, if it is of the first failed instant."""
        if not self.failures or (t == self.failures[0][1] and
                                 name not in [f[0] for f in self.failures]):
            self.failures.append((name, t, status, message))

    def wall_s(self):
        """The stepping loop's wall time as ecos's log stamps it, or None."""
        end = self.finished or self.last_stamp
        return end - self.started if self.started is not None and end is not None else None


class EcosEngine:
    """The system run by the ecos program (the interface of harness/engines/__init__.py).

    Parameters
    ----------
    system : harness.core.system.System
    stop, step : float
        Stop time and communication step [s].
    log_path : str or pathlib.Path, optional
        Where ecos's log goes (default: the engine's scratch folder, removed by free()).
    """
    name = "ecos"
    algorithm = COUPLING

    def __init__(self, system, stop, step, log_path=None):
        self.n = steps_for(stop, step)
        self.system, self.stop, self.step = system, stop, step
        self.columns = output_columns(system)
        self.not_recorded = outputs_of(system, unrecorded_outputs)
        self.program = ecos_program()
        self.log_path = Path(log_path) if log_path else None
        self.wall_s, self.interrupted = None, False
        self.info = {"coupling": COUPLING, "ecospy": ecospy_version()}
        if self.not_recorded:
            self.info["not_recorded"] = self.not_recorded
        self.work = None            # the scratch folder of initialise() and run()
        self.command = self.components = None

    def initialise(self, settings):
        """Write the SSP of the system with `settings` (ecos applies them itself) and what
        ecos needs beside it into a scratch folder, so that every refusal (a bad setting, an
        ecos that does not start) comes before any row."""
        self.work = tempfile.mkdtemp(prefix="t3nwr_ecos_")
        program = runnable_copy(self.program, self.work)
        ssp = Path(self.work) / "system.ssp"
        export_ssp(self.system, settings, ssp, self.stop, self.step, integer_enumerations=True)
        sets, self.components = ssp_facts(ssp)
        if len(sets) > 1:
            raise CosimError(f"the SSP has several parameter sets {sets}; ecos applies one")
        config = Path(self.work) / "csv_config.xml"
        write_csv_config(config, self.columns)
        # ecos 0.7.2 stops one step short of --stopTime (its last row is at stop - h)
        self.command = [str(program), "simulate", "--path", str(ssp),
                        "--stopTime", repr(self.stop + self.step / 2),
                        "--stepSize", repr(self.step), "--csvConfig", str(config),
                        "-l", "info"] + (["--parameterSet", sets[0]] if sets else [])

    def run(self, on_row, progress=None, should_stop=None):
        """Run ecos on the SSP that initialise() wrote, pass its rows on as they come; raises
        CosimError for a failed step (after the rows up to it) or a failed ecos."""
        log_path = self.log_path or Path(self.work) / LOG_NAME
        log_path.parent.mkdir(parents=True, exist_ok=True)
        self._simulate(self.command, self.work, log_path, self.components, on_row, progress,
                       should_stop or (lambda: False))
        return self.wall_s

    def _simulate(self, command, work, log_path, components, on_row, progress, should_stop):
        """Run ecos, pass its rows on, stop it at the first failed step or when told."""
        env = {**os.environ, "TMPDIR": work, "T3NWR_FMU_LOG": "1"}   # ecos unzips into TMPDIR
        tail, watch = CsvTail(work), LogWatch(log_path, components)
        kept_until = None       # after a failed step: the last row to keep (its start time)
        stop_by = None          # then: when to stop ecos even before it wrote a later row
        seen_past = False       # a row after kept_until was read: the kept ones are all in
        rows, last_time = 0, None
        start = time.perf_counter()
        try:
            with open(log_path, "w") as log:
                # its own session: a Ctrl-C reaches this process only, which then stops ecos
                process = subprocess.Popen(command, cwd=work, env=env, stdout=log,
                                           stderr=subprocess.STDOUT, start_new_session=True,
                                           preexec_fn=die_with_parent)
            try:
                while True:
                    done = process.poll() is not None
                    watch.read()
                    if watch.failures and kept_until is None:
                        # ecos steps on after a failure; its CSV rows up to the failed step
                        # may still be in its buffers, so it is stopped once a later row
                        # shows (or soon after)
                        kept_until = watch.failures[0][1]
                        stop_by = time.perf_counter() + FLUSH_WAIT_S
                    if not self.interrupted and should_stop():
                        self.interrupted = True
                    if (seen_past or (stop_by is not None and time.perf_counter() > stop_by)
                            or self.interrupted) and process.poll() is None:
                        process.terminate()
                    for iteration, fields in tail.rows():
                        t = iteration * self.step
                        past = kept_until is not None and t > kept_until + self.step / 2
                        seen_past = seen_past or past
                        if iteration > self.n or past:
                            continue
                        on_row(t, [to_number(fields[c]) for c in self.columns])
                        rows, last_time = rows + 1, t
                    if progress is not None and last_time is not None:
                        progress(min(rows - 1, self.n), self.n)
                    if done:
                        break
                    time.sleep(POLL_S)
            except BaseException:
                if process.poll() is None:      # Ctrl-C without should_stop: ecos ends too
                    process.kill()
                raise
            code = process.wait()
        finally:
            tail.close()
        self.info["ecos_process_s"] = round(time.perf_counter() - start, 3)
        if self.log_path:
            self.info["ecos_log"] = str(log_path)
        self.wall_s = watch.wall_s()
        if watch.failures:
            raise CosimError("; ".join(failure_text(*failure) for failure in watch.failures))
        if self.interrupted:
            return
        if code != 0:
            said = "; ".join(watch.errors[-3:]) or self._log_hint(log_path)
            raise CosimError(f"ecos exited with code {code} at t = {last_time} s: {said}")
        if rows != self.n + 1:
            raise CosimError(f"ecos wrote {rows} rows, expected {self.n + 1} "
                             f"({self._log_hint(log_path)})")

    def _log_hint(self, log_path):
        """Where the user reads ecos's log: the file, or its last lines when it goes with the
        scratch folder."""
        if self.log_path:
            return f"see {log_path}"
        lines = Path(log_path).read_text(errors="replace").strip().splitlines()[-3:]
        return "ecos's log ends: " + " | ".join(lines)

    def free(self):
        """Remove the scratch folder (ecos ran in its own process, which has ended)."""
        if self.work is not None:
            shutil.rmtree(self.work, ignore_errors=True)
            self.work = None


def failure_text(name, t, status, message):
    """A failed step of ecos's log, as the user reads it."""
    if status == "no instance":
        return f"{name}: the FMU did not load: {message}"
    said = f": {message}" if message else ""
    return f"{name}: fmi2DoStep(t = {t:.6g} s) returned {status}{said}"


def die_with_parent():
    """In the child before exec: end ecos if this process dies (a killed run)."""
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
