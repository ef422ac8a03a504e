"""The co-simulation harness of t3nwr: the project's FMUs (or anyone's) run by our masters,
libcosim, ecos or the in-process reference, and the studies of the README.

The public Python interface (docs/python-api.md)::

    from harness import load_system, run
    from harness.core.metrics import tracking_rmse
    result = run(load_system("harness/configs/paper.toml", "dist"), stop=20.0, step=1e-3)
    print(result.ended, tracking_rmse(result))

Layers, each importing only those below it (tests/test_layers.py checks it):

* ``harness.core``: the FMI layer, system descriptions (TOML, SSP), wiring, the masters and
  their loop in C, results, metrics, observers and the definition of tracking error;
* ``harness.engines``: one interface over our masters, libcosim, ecos and the reference, and
  ``run`` over all of them;
* ``harness.studies`` and ``harness.benchmark``: the studies and the speed benchmark;
* the command line: ``harness/cli.py`` (the ``t3nwr`` command, ``python -m harness`` from a
  checkout), ``harness/cosim.py`` and ``harness/bench.py``; a study's command line is its
  module's ``main`` (``t3nwr compare`` runs ``harness.studies.compare.main``).
"""
# imported when first asked for, so that importing any part of the harness stays light
# {public name: (module, name there)}
PUBLIC = {"run": ("harness.engines.execution", "run"),
          "Result": ("harness.core.result", "Result"),
          "load_system": ("harness.core.config", "load_config"),
          "CosimError": ("harness.core.errors", "CosimError")}
__all__ = list(PUBLIC)


def __getattr__(name):
    """``harness.run``, ``harness.Result``, ``harness.load_system``, ``harness.CosimError``."""
    if name not in PUBLIC:
        raise AttributeError(f"module 'harness' has no attribute {name!r}")
    import importlib

    module, attribute = PUBLIC[name]
    return getattr(importlib.import_module(module), attribute)
