"""The FMUs' scripts: one pythonfmu slave script per FMU (``*_fmu.py``, thin classes over the
mathematics of t3nwr and the shared slave code of t3nwr_fmu), and the build's native side
(``fmu_src.native``: the loader that becomes each FMU's Linux binary, and the Python runtime a
standalone FMU carries).

Importable as ``fmu_src.t3_controller_fmu`` and so on, for the build and the tests.  An FMU
carries its own script (at the top of its resources folder, as pythonfmu names it), t3nwr and
t3nwr_fmu, never this package.  (fmu_src/t3nwr and fmu_src/t3nwr_fmu are the packages t3nwr
and t3nwr_fmu, installed beside it: pyproject.toml.)
"""
