"""The co-simulation harness of t3nwr: the project's FMUs run by our masters, libcosim, ecos or
the in-process reference, and the studies of the README.

Layers, each importing only those below it (tests/test_layers.py checks it):

* ``harness.core``: the FMI layer, system descriptions (TOML, SSP), wiring, the masters and
  their loop in C, result files and the definition of tracking error;
* ``harness.engines``: one interface over our masters, libcosim, ecos and the reference;
* ``harness.studies`` and ``harness.benchmark``: the studies and the speed benchmark;
* the commands ``harness/cosim.py``, ``compare.py``, ``robustness.py``, ``tune.py``,
  ``convergence.py``, ``ablations.py``, ``unseen_plants.py``, ``bench.py``, and over them
  ``harness/cli.py``, the installed ``t3nwr`` command (docs/install.md).
"""
