"""The FMUs' Python side: one pythonfmu slave script per FMU (``*_fmu.py``, thin classes
over the mathematics of t3nwr) and the modules they share (``nwr_fmu_base``,
``sampled_controller_base``, ``robot_fmu_base``, ``value_cache``, ``t3_parameters``).

Every FMU carries this package, holding the shared modules only, in its resources folder
beside its script, so a slave imports them as ``fmu_src.<module>`` both inside an FMU and
from an installed or checked-out t3nwr (build_fmu.py).  ``fmu_src.native`` is the build's
side: the native loader and the standalone runtime, which no slave imports.  The package
imports nothing itself: an FMU loads it in hosts of every kind.
"""
