"""t3nwr as a package: the `t3nwr` command (harness/cli.py), the extras a command names when
missing (harness/core/extras.py), where an installed t3nwr writes, and the FMUs' own files.

The slow tests install the wheel as a user would: `python -m build --wheel` from a copy of the
checkout, `pip install` into a fresh venv outside it (one with the core install, one with
[all], each made once per session), and the `t3nwr` command run from another folder, with no
path of the checkout in its environment.
"""
import importlib
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import build_fmu
from conftest import ROOT
from harness import cli
from harness.core import config, extras
from harness.core.extras import MissingExtra
from harness.engines import ecos as ecos_engine
from harness.engines import libcosim as libcosim_engine

# in a venv's environment: nothing that points back at the checkout or its FMUs
LEFT_OUT_OF_VENVS = ("PYTHONPATH", "T3NWR_FMU_FOLDER", "T3NWR_NATIVE_FOLDER", "VIRTUAL_ENV")
# files of an FMU's resources that are not its own sources
NOT_SOURCES = re.compile(r"^resources/(pythonfmu/|fmi_bridge\.py$|slavemodule\.txt$|"
                         r"source_hash\.txt$)")


# ---- the command ---------------------------------------------------------------------------

def test_every_subcommand_is_a_command_modules_main():
    for name, command in cli.COMMANDS.items():
        assert callable(importlib.import_module(command.module).main), name
    assert set(cli.COMMANDS) >= {"build", "cosim", "compare", "robustness", "tune",
                                 "convergence", "ablations", "unseen-plants",
                                 "reference-family", "robot", "montecarlo", "bench"}


def test_a_subcommand_gets_every_argument_after_its_name(monkeypatch):
    seen = []

    def main(argv):
        seen.append((argv, sys.argv[0]))
        return 3

    monkeypatch.setattr(importlib.import_module("harness.studies.compare"), "main", main)
    before = sys.argv[0]
    assert cli.dispatch(["compare", "--out", "x", "--set", "a.b=-1", "-h"]) == 3
    assert seen == [(["--out", "x", "--set", "a.b=-1", "-h"], "t3nwr compare")]
    assert sys.argv[0] == before


def test_a_subcommands_help_is_its_modules_under_its_name(capsys):
    with pytest.raises(SystemExit) as ended:
        cli.dispatch(["build", "--help"])
    assert ended.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: t3nwr build ") and "--standalone" in out


def test_an_unknown_subcommand_is_refused(capsys):
    with pytest.raises(SystemExit) as ended:
        cli.dispatch(["simulate"])
    assert ended.value.code == 2
    assert "invalid choice: 'simulate'" in capsys.readouterr().err


def test_a_missing_extra_ends_the_subcommand_with_its_install_line(monkeypatch):
    def main(argv):
        raise MissingExtra("the tuning", "optuna", "studies")

    monkeypatch.setattr(importlib.import_module("harness.studies.tune"), "main", main)
    assert cli.dispatch(["tune"]) == ("error: the tuning needs optuna, which is not "
                                      "installed: pip install 't3nwr[studies]'")


# ---- the extras ----------------------------------------------------------------------------

def test_the_extras_are_the_pyprojects():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    optional = project["optional-dependencies"]
    for extra, modules in extras.EXTRAS.items():
        for requirement in set(modules.values()):
            assert any(line.startswith(requirement) for line in optional[extra]), requirement
    assert optional["all"] == ["t3nwr[engines,studies]"]
    assert "t3nwr[all]" in optional["test"]
    core = " ".join(project["dependencies"])
    assert not any(name in core for name in ("libcosimpy", "ecospy", "dask", "optuna"))
    assert project["scripts"] == {"t3nwr": "harness.cli:main"}


def test_the_libcosim_engine_without_libcosimpy_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "libcosimpy", None)       # as if not installed
    with pytest.raises(MissingExtra, match=re.escape(
            "the libcosim engine needs libcosimpy, which is not installed: "
            "pip install 't3nwr[engines]'")):
        libcosim_engine.libcosim()


def test_the_ecos_engine_without_ecospy_names_the_extra(monkeypatch):
    real = extras.importlib.util.find_spec
    monkeypatch.setattr(extras.importlib.util, "find_spec",
                        lambda name, *a: None if name == "ecospy" else real(name, *a))
    with pytest.raises(MissingExtra, match=re.escape(
            "the ecos engine needs ecospy, which is not installed: "
            "pip install 't3nwr[engines]'")):
        ecos_engine.ecos_program()


def test_a_missing_module_that_is_not_the_extras_is_raised_as_it_is():
    with pytest.raises(ModuleNotFoundError) as raised:
        with extras.requires("engines", "the test"):
            import t3nwr_no_such_module  # noqa: F401
    assert not isinstance(raised.value, MissingExtra)


# ---- where it writes -----------------------------------------------------------------------

def test_the_fmus_go_to_the_checkouts_dist_or_the_current_folders(monkeypatch, tmp_path):
    assert build_fmu.CHECKOUT and build_fmu.default_out() == ROOT / "dist"
    monkeypatch.setattr(build_fmu, "CHECKOUT", False)           # as installed
    monkeypatch.chdir(tmp_path)
    assert build_fmu.default_out() == tmp_path / "dist"


def test_an_installs_compiled_loop_goes_to_the_users_cache(monkeypatch, tmp_path):
    assert config.build_cache() == config.DIST
    monkeypatch.setattr(config, "CHECKOUT", False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert config.build_cache() == tmp_path / "t3nwr"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert config.build_cache() == Path.home() / ".cache" / "t3nwr"


# ---- the FMUs' own files -------------------------------------------------------------------

def test_an_fmus_resources_hold_its_staged_sources_and_each_is_hashed(dist, tmp_path):
    staged = build_fmu.stage_sources("t3_controller_fmu.py", tmp_path)
    files = {p.relative_to(staged).as_posix(): p.read_bytes()
             for p in staged.rglob("*") if p.is_file()}
    assert set(files) == {"t3_controller_fmu.py", *build_fmu.bundled_files()}
    assert {n.partition("/")[0] for n in files} == {"t3_controller_fmu.py", "t3nwr",
                                                    "t3nwr_fmu"}
    assert "t3nwr_fmu/nwr_fmu_base.py" in files and "t3nwr/controller.py" in files
    hashed = {name for name, _ in build_fmu.hashed_files()}
    assert {f"fmu_src/{n}" for n in files} <= hashed
    with zipfile.ZipFile(dist / "T3Controller.fmu") as fmu:
        own = {n[len("resources/"):]: fmu.read(n) for n in fmu.namelist()
               if n.startswith("resources/") and not NOT_SOURCES.match(n)}
    assert own == files


def test_an_fmu_imports_its_modules_from_its_own_resources(dist, tmp_path):
    """In a fresh Python where the checkout is importable too, the FMU's code comes from the
    FMU's resources folder."""
    code = ("import json, sys, fmpy; fmpy.extract(sys.argv[1], unzipdir=sys.argv[2]); "
            "fmpy.simulate_fmu(sys.argv[2], stop_time=0.002, step_size=1e-3); "
            "print(json.dumps({m: sys.modules[m].__file__ for m in "
            "('t3nwr_fmu', 't3nwr_fmu.nwr_fmu_base', 't3nwr', 't3_controller_fmu')}))")
    r = subprocess.run([sys.executable, "-c", code, str(dist / "T3Controller.fmu"),
                        str(tmp_path / "unzipped")], capture_output=True, text=True,
                       cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    files = json.loads(r.stdout.strip().splitlines()[-1])
    for module, file in files.items():
        assert Path(file).is_relative_to(tmp_path / "unzipped" / "resources"), module


# ---- the wheel, installed ------------------------------------------------------------------

def venv_env(venv):
    """The environment a venv's command runs in: its bin first, nothing of the checkout."""
    env = {k: v for k, v in os.environ.items() if k not in LEFT_OUT_OF_VENVS}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return env


def in_venv(venv, *args, cwd, env=None, timeout=900):
    """Run `args` (the first one a program of the venv's bin/) in `cwd`."""
    return subprocess.run([str(venv / "bin" / args[0]), *map(str, args[1:])], cwd=cwd,
                          env={**venv_env(venv), **(env or {})}, capture_output=True,
                          text=True, timeout=timeout)


def copy_of_checkout(target):
    """The sources a wheel is built from, copied (the build writes build/ and *.egg-info
    beside them, never in the checkout)."""
    shutil.copytree(ROOT, target, ignore=shutil.ignore_patterns(
        ".git", "dist", "build", "out", "*.egg-info", "__pycache__", ".venv*",
        ".pytest_cache"))
    return target


@pytest.fixture(scope="session")
def wheel(tmp_path_factory):
    """The wheel `python -m build --wheel` makes of the checkout."""
    folder = tmp_path_factory.mktemp("wheel")
    sources = copy_of_checkout(folder / "sources")
    r = subprocess.run([sys.executable, "-m", "build", "--wheel", "--outdir",
                        str(folder / "out"), str(sources)], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    [path] = (folder / "out").glob("t3nwr-*.whl")
    return path


def make_venv(folder, requirement):
    """A fresh venv at `folder` with `requirement` installed by pip (without compiling the
    bytecode, which halves the install's time: Python compiles what it imports, into
    __pycache__ folders, which site_packages_files leaves out)."""
    r = subprocess.run([sys.executable, "-m", "venv", str(folder)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    r = in_venv(folder, "python", "-m", "pip", "install", "-q", "--no-compile", requirement,
                cwd=folder)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return folder


@pytest.fixture(scope="session")
def core_venv(tmp_path_factory, wheel):
    """A venv with the core install of the wheel."""
    return make_venv(tmp_path_factory.mktemp("venv") / "core", str(wheel))


@pytest.fixture(scope="session")
def full_venv(tmp_path_factory, wheel):
    """A venv with the wheel and every extra a command needs ([all])."""
    return make_venv(tmp_path_factory.mktemp("venv") / "all", f"{wheel}[all]")


@pytest.fixture(scope="session")
def installed_build(tmp_path_factory, core_venv):
    """The FMUs `t3nwr build --out dist` builds in the core venv, run from a folder of its
    own: FOLDER/dist, where an installed `t3nwr cosim` run in FOLDER takes them from."""
    folder = tmp_path_factory.mktemp("installed")
    r = in_venv(core_venv, "t3nwr", "build", "--out", "dist", cwd=folder)
    assert r.returncode == 0, r.stdout + r.stderr
    return folder / "dist"


def site_packages_files(venv):
    """{file: size} of the venv's site-packages, compiled bytecode left out."""
    [site] = (venv / "lib").glob("python3.*/site-packages")
    return {p.relative_to(site): p.stat().st_size for p in site.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


def fmu_entries(path):
    """{entry: bytes} of an FMU, its model description without the guid and the time stamp
    that pythonfmu makes anew in every build."""
    with zipfile.ZipFile(path) as fmu:
        files = {name: fmu.read(name) for name in fmu.namelist()}
    files["modelDescription.xml"] = re.sub(rb'(guid|generationDateAndTime)="[^"]*"',
                                           rb'\1=""', files["modelDescription.xml"])
    return files


@pytest.mark.slow
def test_the_wheel_holds_everything_the_commands_need(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        entry_points = next(zf.read(n).decode() for n in names
                            if n.endswith(".dist-info/entry_points.txt"))
    wanted = {"build_fmu.py"}
    for pattern in ("fmu_src/*.py", "fmu_src/native/*.[chp]*", "harness/**/*.py",
                    "harness/configs/*.toml", "harness/core/native/*.c",
                    "harness/benchmark/native/*.c"):
        wanted |= {p.relative_to(ROOT).as_posix() for p in ROOT.glob(pattern)
                   if "__pycache__" not in p.parts}
    wanted |= set(build_fmu.bundled_files())
    assert wanted <= names, sorted(wanted - names)
    assert not any(n.startswith(("tests/", "fmu_src/t3nwr", "dist/")) for n in names)
    assert "t3nwr = harness.cli:main" in entry_points


@pytest.mark.slow
def test_the_installed_build_equals_the_checkouts(core_venv, installed_build, tmp_path):
    """The same Python (the venv's) builds from the wheel and from the checkout: the same
    source hash, model description and every other file of each FMU."""
    r = in_venv(core_venv, "python", "-c", "import build_fmu; print(build_fmu.SRC)",
                cwd=tmp_path)
    assert "site-packages" in r.stdout, r.stdout + r.stderr          # the wheel's sources
    r = in_venv(core_venv, "python", ROOT / "build_fmu.py", "--out", "checkout",
                cwd=tmp_path, env={"PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'fmu_src'}"})
    assert r.returncode == 0, r.stdout + r.stderr
    models = sorted(p.name for p in installed_build.glob("*.fmu"))
    assert models == sorted(f"{m}.fmu" for m in build_fmu.FMUS.values())
    for name in models:
        installed, checkout = (fmu_entries(installed_build / name),
                               fmu_entries(tmp_path / "checkout" / name))
        assert installed[build_fmu.HASH_ENTRY] == checkout[build_fmu.HASH_ENTRY], name
        assert installed["modelDescription.xml"] == checkout["modelDescription.xml"], name
        assert installed == checkout, name


@pytest.mark.slow
def test_installed_cosim_runs_from_any_folder_and_writes_only_where_told(
        core_venv, installed_build, tmp_path):
    """Run in the folder whose dist/ `t3nwr build` filled, cosim takes the FMUs from there
    (current: it builds none), writes its results into --out, its compiled loop into the
    user's cache, and nothing into site-packages."""
    before = site_packages_files(core_venv)
    work = installed_build.parent
    stamps = {p: p.stat().st_mtime_ns for p in installed_build.iterdir()}
    r = in_venv(core_venv, "t3nwr", "cosim", "--out", tmp_path / "O", "--stop", "1",
                "--no-plots", cwd=work, env={"XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert r.returncode == 0, r.stdout + r.stderr
    metrics = json.loads((tmp_path / "O" / "metrics.json").read_text())
    assert metrics["ended"] == "completed" and metrics["steps"] == 1000
    assert Path(metrics["fmus"]["controller"]) == installed_build / "T3Controller.fmu"
    assert (tmp_path / "O" / "results.csv").stat().st_size > 0
    assert {p: p.stat().st_mtime_ns for p in installed_build.iterdir()} == stamps
    assert sorted(p.name for p in work.iterdir()) == ["dist"]
    assert list((tmp_path / "cache" / "t3nwr" / "native").glob("stepping-*.so"))
    assert site_packages_files(core_venv) == before


@pytest.mark.slow
@pytest.mark.parametrize("args, extra", [
    (("cosim", "--engine", "libcosim"), "engines"),
    (("cosim", "--engine", "ecos"), "engines"),
    (("compare", "--help"), "studies"),
    (("tune", "--help"), "studies"),
])
def test_a_core_install_names_the_extra_a_command_needs(core_venv, installed_build, tmp_path,
                                                        args, extra):
    r = in_venv(core_venv, "t3nwr", *args, "--fmus", installed_build, "--out", "O",
                "--stop", "0.01", cwd=tmp_path) if args[0] == "cosim" else \
        in_venv(core_venv, "t3nwr", *args, cwd=tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert f"which is not installed: pip install 't3nwr[{extra}]'" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_the_full_install_runs_the_other_engines_and_the_studies(full_venv, tmp_path):
    r = in_venv(full_venv, "t3nwr", "cosim", "--engine", "libcosim", "--out", "O",
                "--stop", "0.1", "--no-plots", "--fmus", "fmus", cwd=tmp_path,
                env={"XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert r.returncode == 0, r.stdout + r.stderr
    assert json.loads((tmp_path / "O" / "metrics.json").read_text())["ended"] == "completed"
    modules = sorted({m for modules in extras.EXTRAS.values() for m in modules})
    r = in_venv(full_venv, "python", "-c", "import importlib.util, sys; print([m for m in "
                "sys.argv[1:] if importlib.util.find_spec(m) is None])", *modules, cwd=tmp_path)
    assert r.stdout.strip() == "[]", r.stdout + r.stderr        # every extra's library
    r = in_venv(full_venv, "t3nwr", "compare", "--help", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("usage: t3nwr compare "), r.stderr
