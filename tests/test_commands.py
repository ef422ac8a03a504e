"""The subcommands of `t3nwr` (the command line only: their work is in harness/studies and
harness/benchmark, tested in tests/studies and tests/benchmark): each shows its options and
refuses a bad one before anything runs; compare end to end.  cosim has
tests/test_cosim_cli.py.

Each subcommand shows its options as a user types it (``python -m harness SUBCOMMAND``, a child
process); the refusals run in this process (the module's main, conftest.command_in_process),
the end-to-end runs in a child."""
import importlib
import json

import pytest

from conftest import command_in_process, run_harness
from harness.cli import COMMANDS as SUBCOMMANDS

BASELINES = ("SMCController", "MPCController", "T3FLCController")
# the study's subcommand -> its case log in --out (harness/studies/cluster.py: every study
# takes CLUSTER)
STUDY_LOGS = {"ablations": "ablations_cases", "compare": "compare_cases",
              "montecarlo": "cases", "reference-family": "reference_family_cases",
              "robot": "robot_cases", "robustness": "robustness_cases",
              "tune": "tune_cases", "unseen-plants": "unseen_plants_cases"}
CLUSTER = ("--engine", "--scheduler", "--workers", "--resume", "--no-progress")
# subcommand -> (its options, [(bad arguments, what it says), ...])
COMMANDS = {
    "ablations": (("--out",), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--stop", "3"], "unrecognized arguments: --stop 3")]),
    "bench": (("--out", "--repeats", "--quick"), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--repeats", "0"], "--repeats must be >= 1"),
        (["--repeats", "two"], "argument --repeats: invalid int value: 'two'")]),
    "compare": (("--out", "--master", "--repeats", "--stop", "--no-cases"), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--repeats", "0"], "--repeats must be at least 1"),
        (["--master", "newton"], "argument --master: invalid choice: 'newton'"),
        (["--stop", "soon"], "argument --stop: invalid float value: 'soon'")]),
    "convergence": (("--stop", "--engine"), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--engine", "fmi"], "argument --engine: invalid choice: 'fmi'"),
        (["--stop", "soon"], "argument --stop: invalid float value: 'soon'"),
        (["--out", "x"], "unrecognized arguments: --out")]),
    "montecarlo": (("--samples", "--seed", "--out", "--controller", "--scheduler",
                       "--workers", "--resume", "--stop", "--robot"), [
        (["--samples", "0"], "--samples must be at least 1"),
        (["--stop", "2"], "the following arguments are required: --samples"),
        (["--samples", "2", "--controller", "PID"], "argument --controller: invalid choice"),
        (["--robot", "--samples", "2", "--controller", "T3Controller"],
         ("argument --controller: 'T3Controller' is not a controller with --robot "
          "(choose from T3UnicycleController, KanayamaController)"))]),
    "reference-family": (("--out", "--workers", "--controller", "--part", "--start",
                             "--stop"), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--workers", "0"], "--workers must be at least 1"),
        (["--controller", "PID"], "argument --controller: invalid choice: 'PID'"),
        (["--part", "circle"], "argument --part: invalid choice: 'circle'")]),
    "robot": (("--out", "--step", "--stop", "--tune"), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--step", "fast"], "argument --step: invalid float value: 'fast'")]),
    "robustness": (("--out", "--stop"), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--stop", "soon"], "argument --stop: invalid float value: 'soon'")]),
    "tune": (("--out", "--stop", "--optimizer", "--controller", "--trials", "--batch",
                 "--train", "--heldout", "--seed"), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--stop"], "argument --stop: expected one argument"),
        (["--optimizer", "tpe", "--batch", "0"], "--batch must be at least 1"),
        (["--trials", "25"], "--trials is an option of --optimizer")]),
    "unseen-plants": (("--out",), [
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--out"], "argument --out: expected one argument")]),
}
BAD = [(command, args, said) for command, (_, cases) in COMMANDS.items()
       for args, said in cases] + [
    (study, args + (["--samples", "1"] if study == "montecarlo" else []), said)
    for study in STUDY_LOGS for args, said in (
        (["--workers", "0"], "--workers must be at least 1"),
        (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"],
         "argument --workers: not allowed with argument --scheduler"),
        (["--engine", "fmi"], "argument --engine: invalid choice: 'fmi'"))]


def run(command, *args, timeout=120):
    """`t3nwr COMMAND ARGS` as typed (``python -m harness COMMAND ARGS``), in a child
    process."""
    return run_harness(command, *args, timeout=timeout)


def run_in_process(command, *args):
    """`t3nwr COMMAND ARGS` by the main of the command's module in this process."""
    module = importlib.import_module(SUBCOMMANDS[command].module)
    return command_in_process(module.main, f"t3nwr {command}", *args)


@pytest.mark.parametrize("command", COMMANDS)
def test_help_names_every_option(command):
    r = run(command, "--help")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"usage: t3nwr {command} ")
    for option in COMMANDS[command][0]:
        assert option in r.stdout, option


@pytest.mark.parametrize("study", STUDY_LOGS)
def test_every_study_takes_the_cluster_options(study):
    r = run_in_process(study, "--help")
    assert r.returncode == 0 and all(option in r.stdout for option in CLUSTER), r.stdout


@pytest.mark.parametrize("study, log", STUDY_LOGS.items())
def test_a_study_does_not_write_over_a_log_without_resume(tmp_path, study, log):
    (tmp_path / f"{log}.csv").write_text("key,status,message,params,result\n")
    r = run_in_process(study, "--out", tmp_path,
                       *(["--samples", "1"] if study == "montecarlo" else []))
    assert r.returncode == 2 and f"{log}.csv exists: pass --resume" in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{log}.csv"]


@pytest.mark.parametrize("command, args, said", BAD)
def test_a_bad_option_is_refused_before_anything_runs(tmp_path, command, args, said):
    takes_out = "--out" in COMMANDS[command][0] and "--out" not in args
    r = run_in_process(command, *args, *(["--out", tmp_path / "out"] if takes_out else []))
    assert r.returncode == 2 and said in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_compare_writes_the_table_for_every_controller(tmp_path, dist):
    r = run("compare", "--out", tmp_path, "--stop", "2", "--repeats", "1", "--no-cases",
            timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((tmp_path / "compare.json").read_text())
    names = {row["controller"] for row in summary["paper"]}
    assert names == {"T3Controller", *BASELINES}
    for row in summary["paper"]:
        assert row["ended"] == "completed"
        assert row["wall_s"] > 0 and row["controller_step_us"] > 0
    assert "1.0154" in r.stdout and "0.5014" in r.stdout      # the paper's rows beside ours
    assert (tmp_path / "compare.csv").read_text().count("\n") == 5
    assert (tmp_path / "compare_errors.png").stat().st_size > 10_000


@pytest.mark.slow
def test_reference_family_writes_its_verdicts_and_plot(tmp_path, dist):
    """On a local cluster of one worker: studies on several are tests/studies/test_cluster.py's."""
    r = run("reference-family", "--out", tmp_path, "--part", "start", "--start", "0.8",
            "--start", "2", "--controller", "T3Controller", "--controller", "SMCController",
            "--stop", "12", "--workers", "1", timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((tmp_path / "reference_family.json").read_text())
    runs = {(row["controller"], row["case"]) for row in summary["runs"]}
    assert runs == {(c, f"x1d(0)={x} {o}") for c in ("T3Controller", "SMCController")
                    for x in ("0.8", "2") for o in ("offset", "no offset")}
    assert set(summary["verdicts"]) == {case for _, case in runs}
    assert all(v["ok"] and v["rmse_vs_mpc"] is None for v in summary["verdicts"].values())
    assert "targets met on 4 of 4 members" in r.stdout
    assert (tmp_path / "reference_family.png").stat().st_size > 10_000
