"""The project's own FMUs: their names, where they are built, which are controllers, and the
systems of the studies.

Loading a system builds nothing: `prepared` takes the project's FMUs as built, in dist/ or
the folder T3NWR_FMU_FOLDER names (fmu_folder()), and refuses one that is missing or stale,
naming the command that builds it.  Building is the build command's job (build_fmu.py,
`t3nwr build`); a command that offers to build first calls `build_needed` or `ensure_built`
explicitly before it loads.  `--controller MODEL` swaps one controller FMU of the project for
another in a system that has exactly one.
"""
import os
from pathlib import Path

import build_fmu

from harness.core.config import CONFIGS, DIST, PAPER_CONFIG, load_config
from harness.core.errors import CosimError

SENSOR_ACTUATOR_CONFIG = CONFIGS / "sensor_actuator.toml"
# the folder a process takes the project's FMUs from, when not dist/ (a study's workers that
# were sent them: harness/studies/cluster.py)
FMU_FOLDER_VARIABLE = "T3NWR_FMU_FOLDER"


def fmu_folder():
    """The folder this process takes the project's FMUs from and builds them into: that of
    T3NWR_FMU_FOLDER (set on a scheduler's worker to the copy a study sent it), else dist/."""
    return Path(os.environ.get(FMU_FOLDER_VARIABLE) or DIST)


def controllers(robot=False):
    """The model names of the project's controller FMUs (names ending in Controller): those
    of the chained-form loop, or with `robot` those of the robot's loop (pose in, twist out)."""
    return [model for model in build_fmu.FMUS.values() if model.endswith("Controller")
            and (model in build_fmu.ROBOT_MODELS) == robot]


def fmu_path(model, dist=DIST):
    """Where the project's FMU `model` is built."""
    return Path(dist) / f"{model}.fmu"


def build_project_fmus(paths, dist=DIST):
    """Build the project's FMUs into `dist` when any of `paths` is one of them there.

    Raises
    ------
    CosimError
        When the build fails, with the reason.
    """
    dist = Path(dist)
    own = {fmu_path(model, dist) for model in build_fmu.FMUS.values()}
    if own & {Path(p) for p in paths}:
        try:
            build_fmu.build_all(dist, report_current=False)
        except Exception as exc:    # noqa: BLE001 -- any build failure, told to the user
            raise CosimError(f"building the FMUs into {dist} failed: {exc}") from None


def build_needed(config=PAPER_CONFIG, controller=None, dist=None):
    """Build the project's FMUs into `dist` (default: fmu_folder()) when missing or stale, if
    the system of `config` (with `controller` swapped in) takes any of them from there: what
    a command that runs one system builds before it loads it.

    Raises
    ------
    CosimError
        For a system file that cannot be read, or a build that fails.
    """
    dist = dist or fmu_folder()
    system = load_config(config, dist)
    if controller:
        with_controller(system, controller, dist)
    build_project_fmus(system.fmus.values(), dist)


def check_built(paths, dist=DIST):
    """Refuse any of `paths` that is one of the project's FMUs in `dist` and is missing or
    stale (built from other sources, or by another Python: build_fmu.source_hash).

    Raises
    ------
    CosimError
        Naming each such FMU and the command that builds them.
    """
    dist = Path(dist)
    own = {fmu_path(model, dist) for model in build_fmu.FMUS.values()}
    wanted = sorted(own & {Path(p) for p in paths})
    if not wanted:
        return
    digest = build_fmu.source_hash()
    problems = [f"{path.name} is missing" if not path.exists() else
                f"{path.name} is stale (built from other sources, or by another Python)"
                for path in wanted if not (build_fmu.is_current(path, digest) or
                                           build_fmu.is_current(path, digest + "-standalone"))]
    if problems:
        raise CosimError(f"the project's FMUs in {dist}: {', '.join(problems)}; build them "
                         f"with `t3nwr build --out {dist}` (from a checkout: "
                         f"`python build_fmu.py --out {dist}`)")


def ensure_built(dist=None):
    """Build every FMU of the project into `dist` (default: fmu_folder()) when missing or
    stale."""
    dist = dist or fmu_folder()
    build_project_fmus([fmu_path(model, dist) for model in build_fmu.FMUS.values()], dist)


def controller_instance(system):
    """The name of the system's one FMU instance that is a project controller; CosimError
    when there is none or more than one."""
    names = set(controllers()) | set(controllers(robot=True))
    found = [name for name, path in system.fmus.items() if Path(path).stem in names]
    if len(found) != 1:
        raise CosimError(f"--controller: the system needs exactly one controller FMU of the "
                         f"project ({', '.join(sorted(names))}) to replace; it has "
                         f"{len(found)}: {', '.join(found) or 'none'}")
    return found[0]


def with_controller(system, model, dist=None):
    """The system with its controller FMU replaced by the project's controller `model`, from
    `dist` (default: fmu_folder())."""
    dist = dist or fmu_folder()
    instance = controller_instance(system)
    robot = Path(system.fmus[instance]).stem in build_fmu.ROBOT_MODELS
    if model not in controllers(robot):
        raise CosimError(f"--controller {model!r}: not one of {', '.join(controllers(robot))}"
                         + (" (the robot's controllers)" if robot else ""))
    system.fmus[instance] = fmu_path(model, dist)
    return system


def case_system(config, controller):
    """The system of a study's case: the system file `config` with the project's controller
    `controller` swapped in, its FMUs those of fmu_folder() (as a worker has them: nothing is
    built)."""
    fmus = fmu_folder()
    return with_controller(load_config(config, fmus), controller, fmus)


def prepared(config=PAPER_CONFIG, controller=None, dist=None):
    """The system of a system file, with `controller` swapped in (a model name, or None),
    its FMUs taken as built in `dist` (default: fmu_folder()): every file there, the
    project's current (check_built).

    Raises
    ------
    CosimError
        For a system that cannot be read, a file that is missing, or a project FMU that is
        missing or stale (with the command that builds it).
    """
    dist = dist or fmu_folder()
    system = load_config(config, dist)
    if controller:
        with_controller(system, controller, dist)
    check_built(system.fmus.values(), dist)
    system.check_files()
    return system
