"""The Python half of our FMI layer (the C half is fmu_loader.c beside it).

The loader implements the FMI 2.0 co-simulation functions itself and calls the slave classes'
pythonfmu API (``do_step``, ``get_real``, ...) directly.  Two things are easier said in
Python, and live here:

* :func:`make_slave` imports the FMU's script named in ``resources/slavemodule.txt`` and makes
  an instance of the slave class it defines.  When the Python that runs the FMU lacks a package
  the code imports, the error says which package, which Python, and what to do.  A standalone
  FMU in a Python host of its runtime's version that lacks the packages takes its own.
* :func:`describe_exception` turns an exception that escaped the slave into the text of a log
  message.

Only the standard library is imported here: this module must load where numpy does not.
"""
import importlib
import sys
import traceback
from pathlib import Path

from pythonfmu import Fmi2Slave

# a standalone FMU's runtime, from its resources folder (fmu_src/native/standalone.py)
RUNTIME = "python"


class SlaveImportError(RuntimeError):
    """The FMU's code cannot be imported by the Python that runs it."""


def make_slave(resources, instance_name, visible):
    """A new instance of the slave class of the FMU unzipped at `resources` (its resources
    folder)."""
    cls = slave_class(resources)
    return cls(instance_name=instance_name, resources=resources, visible=bool(visible))


def slave_class(resources):
    """The class of the FMU's script that derives from pythonfmu's Fmi2Slave (the loader has
    put the resources folder first on sys.path, to import this module)."""
    module_name = (Path(resources) / "slavemodule.txt").read_text().strip()
    try:
        module = import_script(module_name, resources)
    except ModuleNotFoundError as exc:
        raise SlaveImportError(missing_package_message(exc, resources)) from None
    classes = [value for value in vars(module).values()
               if isinstance(value, type) and issubclass(value, Fmi2Slave)
               and value.__module__ == module.__name__]
    if len(classes) != 1:
        raise SlaveImportError(f"{module_name}.py defines {len(classes)} classes deriving from "
                               "Fmi2Slave; an FMU's script defines exactly one")
    return classes[0]


def import_script(module_name, resources):
    """Import the FMU's script.  Where a package is missing and the FMU carries a runtime of
    this Python's version, its site-packages join the end of sys.path and the import is tried
    again: the host's own packages still come first."""
    before = set(sys.modules)
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError:
        site = bundled_site_packages(resources)
        if site is None or site in sys.path:
            raise
        # what the failed import left half-loaded goes, so the retry loads it anew, with the
        # FMU's packages beside the host's
        for name in set(sys.modules) - before:
            del sys.modules[name]
        sys.path.append(site)
        return importlib.import_module(module_name)


def bundled_site_packages(resources):
    """The site-packages of the runtime a standalone FMU carries, if it is for this Python's
    version; else None."""
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = Path(resources) / RUNTIME / "lib" / version / "site-packages"
    return str(site) if site.is_dir() else None


def missing_package_message(exc, resources):
    """What a user needs to know when the FMU's code imports a package this Python lacks."""
    package = (exc.name or str(exc)).split(".")[0]
    python = f"Python {sys.version.split()[0]} ({sys.executable or 'embedded'})"
    carried = sorted(p.name for p in (Path(resources) / RUNTIME / "lib").glob("python3.*"))
    if carried:
        remedy = (f"this FMU carries {carried[0].replace('python', 'Python ')} with its "
                  "packages, which serve a host without Python, or a Python host of that "
                  f"version; in this host, install {package} (python -m pip install {package})")
    else:
        remedy = (f"install it into that Python (python -m pip install {package}), or take "
                  "the standalone FMU (build_fmu.py --standalone), which carries its own")
    return (f"the FMU's code imports {package}, which the {python} running it does not "
            f"have: {remedy}")


def describe_exception(kind, value, trace):
    """The text of a log message for an exception that escaped the slave: the error first,
    then where it was raised."""
    if value is None:
        value = kind()
    last = "".join(traceback.format_exception_only(kind, value)).strip()
    if isinstance(value, SlaveImportError):
        return last.split(": ", 1)[-1]
    where = "".join(traceback.format_tb(trace)[-3:]).rstrip() if trace is not None else ""
    return f"{last}\n{where}" if where else last
