"""The optional parts of an install, and what a command says when one is missing.

The core install (``pip install t3nwr``) builds the FMUs and runs them on our master; the
other engines and the studies need libraries of their own, installed as extras of the
package (pyproject.toml, docs/install.md)::

    with requires("engines", "the libcosim engine"):
        from libcosimpy.CosimExecution import CosimExecution

Where the import fails for want of one of the extra's libraries, the error says so and how to
install it (`MissingExtra`, a CosimError: the commands print it as their other errors); a
module missing that is not the extra's is raised as it is.
"""
import contextlib
import importlib.util

from harness.core.errors import CosimError

# extra -> {top-level module: the requirement that brings it}
EXTRAS = {
    "engines": {"libcosimpy": "libcosimpy", "ecospy": "ecospy"},
    "studies": {"dask": "dask[distributed]", "distributed": "dask[distributed]",
                "pyarrow": "pyarrow", "tqdm": "tqdm", "optuna": "optuna", "cmaes": "cmaes"},
}


class MissingExtra(CosimError):
    """A part of the program needs a library of an extra that is not installed."""

    def __init__(self, user, module, extra):
        self.user, self.module, self.extra = user, module, extra
        super().__init__(f"{user} needs {EXTRAS[extra][module]}, which is not installed: "
                         f"pip install 't3nwr[{extra}]'")


@contextlib.contextmanager
def requires(extra, user):
    """Imports in this block that fail for want of a library of `extra` raise MissingExtra
    naming `user` (what needs it, e.g. "the libcosim engine").

    Raises
    ------
    MissingExtra
        When a module of the extra is not installed.
    KeyError
        For an extra that is not one of EXTRAS.
    """
    modules = EXTRAS[extra]
    try:
        yield
    except ModuleNotFoundError as exc:
        top = (exc.name or "").partition(".")[0]
        if top not in modules:
            raise
        raise MissingExtra(user, top, extra) from None


def find(module, extra, user):
    """The import spec of `module`, one of the extra's, found without importing it (a library
    that loads a native library at import, such as ecospy).

    Raises
    ------
    MissingExtra
        When it is not installed.
    """
    if module not in EXTRAS[extra]:
        raise KeyError(f"{module} is not a module of the extra {extra!r}")
    spec = importlib.util.find_spec(module)
    if spec is None:
        raise MissingExtra(user, module, extra)
    return spec
