"""Case functions for tests/studies/test_cluster.py that the workers import (the cluster
fixture puts this folder on their PYTHONPATH).

* :func:`run_fmu` runs the FMU its parameters name (CrashingFmu, tests/studies/crashing_fmu.py,
  built with the project's binary) with fmpy, and returns the last time and output; with
  ``crash`` set the FMU kills the worker process with a segmentation fault in its step.
* :func:`run` is a case with no FMU at all (the resume test's)."""


def run_fmu(params):
    import fmpy

    start_values = {"gain": params["gain"], "crash": params["crash"],
                    "crash_time": params["crash_time"], "attempts": params["attempts"]}
    result = fmpy.simulate_fmu(params["fmu"], stop_time=params["stop"],
                               output_interval=params["step"], start_values=start_values,
                               output=["y"])
    return {"time": float(result["time"][-1]), "y": float(result["y"][-1]),
            "rows": len(result)}


def run(params):
    return {"twice": 2 * params["x"]}
