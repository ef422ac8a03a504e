"""What the project's pythonfmu slaves share, apart from the mathematics (t3nwr): the base
slave with its variables, checks, error logging and FMU state (nwr_fmu_base), the baselines'
sampled-data slave (sampled_controller_base), the robot FMUs' variables (robot_fmu_base), the
FMU side of the loader's value cache (value_cache) and the proposed controller's parameters
(t3_parameters).

Every FMU carries this package whole in its resources folder, beside its script and t3nwr,
and a script imports it as ``t3nwr_fmu.<module>`` inside an FMU and from an installed or
checked-out t3nwr alike (build_fmu.py).  It imports nothing itself.
"""
