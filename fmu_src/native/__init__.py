"""The FMUs' native side, used by build_fmu.py: the loader that becomes each FMU's Linux
binary (loader.py, fmu_loader.c, python_runtime.c, and its Python half fmi_bridge.py, which
goes into the FMU's resources) and the Python runtime a standalone FMU carries
(standalone.py)."""
