"""One co-simulation of a project controller on the paper's system, as a case of a study
(harness/studies/cluster.py): what the comparison, the tuning and the reference family run,
case by case."""
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from harness.core.config import PAPER_CONFIG
from harness.core.errors import CosimError
from harness.core.system import split_name
from harness.engines.master import simulate_system
from harness.studies.catalog import case_system, controller_instance
from harness.studies.cluster import Case
from harness.studies.metrics import tracking_summary

BOUND = 0.2      # the late error every controller of the comparison stays below


def case(controller, name, settings=None, stop=20.0, master="gauss-seidel", keep=False):
    """The Case of `controller` on the paper's system with `settings` ({(fmu, variable):
    value}), keyed 'controller/name'; `keep` keeps the error trajectories (every 10th
    point)."""
    return Case(f"{controller}/{name}", {
        "controller": controller, "case": name, "stop": stop, "master": master, "keep": keep,
        "settings": {f"{fmu}.{var}": value for (fmu, var), value in (settings or {}).items()}})


def run_case(params):
    """A case's summary dict (Case.params of :func:`case`); runs on a worker."""
    system = case_system(PAPER_CONFIG, params["controller"])
    settings = {split_name(k, "setting"): float(v) for k, v in params["settings"].items()}
    stop, master = params["stop"], params["master"]
    row = {"controller": params["controller"], "case": params["case"], "master": master}
    step_us = {}
    try:
        t, cols, wall = simulate_system(system, master, stop, 1e-3, settings, step_us)
    except CosimError as exc:
        return {**row, "ended": f"error: {exc}", "tracks": False}
    e, summary = tracking_summary(t, cols, system.tracking, stop, BOUND)
    name = controller_instance(system)
    row.update(ended="completed", **summary, wall_s=wall, controller_step_us=step_us[name],
               peak_u=[float(np.abs(cols[f"{name}.u{i}"]).max()) for i in (1, 2)])
    if params["keep"]:
        row["trajectory"] = {"time": t[::10].tolist(), "e": e[::10].T.tolist()}
    return row


def pool(workers):
    """A pool of `workers` fresh processes (spawned: no FMU state is inherited), for runs
    that are timed on this machine."""
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
