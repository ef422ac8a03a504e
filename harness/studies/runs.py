"""One co-simulation of a project controller on the paper's system, as a case of a study
(harness/studies/cluster.py): what the comparison, the tuning and the reference family run,
case by case, on the engine each case names (harness/studies/engine_choice.py)."""
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from harness.core.config import PAPER_CONFIG
from harness.core.errors import CosimError
from harness.core.metrics import tracking_errors, tracking_summary
from harness.core.system import split_name
from harness.studies import engine_choice
from harness.studies.catalog import case_system, controller_instance
from harness.studies.cluster import Case

BOUND = 0.2      # the late error every controller of the comparison stays below


def case(controller, name, settings=None, stop=20.0, master="gauss-seidel", keep=False,
         engine=engine_choice.DEFAULT):
    """The Case of `controller` on the paper's system with `settings` ({(fmu, variable):
    value}), keyed 'controller/name' (with '@engine' off the master); `keep` keeps the error
    trajectories (every 10th point)."""
    return Case(engine_choice.keyed(f"{controller}/{name}", engine), engine_choice.with_engine({
        "controller": controller, "case": name, "stop": stop, "master": master, "keep": keep,
        "settings": {f"{fmu}.{var}": value for (fmu, var), value in (settings or {}).items()}},
        engine))


def run_case(params):
    """A case's summary dict (Case.params of :func:`case`); runs on a worker."""
    system = case_system(PAPER_CONFIG, params["controller"])
    settings = {split_name(k, "setting"): float(v) for k, v in params["settings"].items()}
    stop, master = params["stop"], params["master"]
    row = {"controller": params["controller"], "case": params["case"], "master": master,
           **engine_choice.named(params)}
    try:
        result = engine_choice.completed_run(system, params, stop, 1e-3, settings, master)
    except CosimError as exc:
        return {**row, "ended": f"error: {exc}", "tracks": False}
    summary = tracking_summary(result, BOUND)
    name = controller_instance(system)
    row.update(ended="completed", **summary, wall_s=result.wall_s,
               controller_step_us=result.step_us.get(name),
               peak_u=[float(np.abs(result[f"{name}.u{i}"]).max()) for i in (1, 2)])
    if params["keep"]:
        e = tracking_errors(result)
        row["trajectory"] = {"time": result.time[::10].tolist(), "e": e[::10].T.tolist()}
    return row


def pool(workers):
    """A pool of `workers` fresh processes (spawned: no FMU state is inherited), for runs
    that are timed on this machine."""
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
