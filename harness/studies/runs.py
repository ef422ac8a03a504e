"""One co-simulation of a project controller on the paper's system, as a job for a process
pool: what the comparison and the tuning run, case by case."""
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from harness.core.config import load_config
from harness.core.errors import CosimError
from harness.engines.master import simulate_system
from harness.studies.catalog import controller_instance, with_controller
from harness.studies.metrics import tracking_summary

BOUND = 0.2      # the late error every controller of the comparison stays below


def run_case(job):
    """(controller, case, settings, stop, master, keep) -> summary dict (with the error
    trajectories every 10th point when keep); runs in a worker process."""
    controller, case, settings, stop, master, keep = job
    system = with_controller(load_config(), controller)
    row = {"controller": controller, "case": case, "master": master}
    step_us = {}
    try:
        t, cols, wall = simulate_system(system, master, stop, 1e-3, settings, step_us)
    except CosimError as exc:
        return {**row, "ended": f"error: {exc}", "tracks": False}
    e, summary = tracking_summary(t, cols, system.tracking, stop, BOUND)
    name = controller_instance(system)
    row.update(ended="completed", **summary, wall_s=wall, controller_step_us=step_us[name],
               peak_u=[float(np.abs(cols[f"{name}.u{i}"]).max()) for i in (1, 2)])
    if keep:
        row["trajectory"] = {"time": t[::10].tolist(), "e": e[::10].T.tolist()}
    return row



def pool(workers):
    """A pool of `workers` fresh processes (spawned: no FMU state is inherited)."""
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
