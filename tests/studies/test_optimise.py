"""harness/studies/optimise.py: gain tuning by an optimiser.  The optimisers on a known
objective (no simulation), the pieces of the objective and the report, and the command end to
end on a local cluster: its files, its objective recomputed from its log, its resume, and its
parameter file run by cosim.py."""
import csv
import json
import math
import subprocess
import tomllib

import pytest

from conftest import cosim_in_process, harness_command, run_harness
from harness.cosim import read_set_file
from harness.studies import montecarlo, optimise, searched_gains
from harness.studies.cluster import FMU_FOLDER_VARIABLE

SPACE = optimise.Space.of("T3Controller")
OPTIMUM = {"learning_rate": 7.0, "phi_filter_time": 0.03}


def bowl(candidates):
    """A smooth objective with its minimum, 0, at OPTIMUM (inside the span)."""
    return [sum(math.log(g[k] / OPTIMUM[k]) ** 2 for k in OPTIMUM) for g in candidates]


def test_the_space_is_the_grid_search_s_span_on_each_gain():
    centres = searched_gains.FIRST_CUT["T3Controller"][1]
    for name, (low, high) in SPACE.bounds.items():
        assert (low, high) == pytest.approx((0.4 * centres[name], 2.5 * centres[name]))
    grid = SPACE.grid(3)
    assert len(grid) == 9 and len({tuple(g.values()) for g in grid}) == 9
    assert grid[4] == pytest.approx({k: math.sqrt(lo * hi)
                                     for k, (lo, hi) in SPACE.bounds.items()})


def test_a_span_widens_every_gain_about_its_first_cut():
    wide = optimise.Space.of("T3Controller", (0.1, 10.0))
    centres = searched_gains.FIRST_CUT["T3Controller"][1]
    assert wide.bounds == {k: (c * 0.1, c * 10.0) for k, c in centres.items()}
    for span in ((1.0, 2.0), (0.5, 1.0), (-1.0, 2.0)):
        with pytest.raises(ValueError, match="from below 1 to above 1"):
            optimise.Space.of("T3Controller", span)


@pytest.mark.parametrize("name", optimise.OPTIMIZERS)
def test_each_optimizer_stays_in_the_span_and_in_its_budget_and_repeats_itself(name):
    batches = []

    def evaluate(candidates):
        batches.append(len(candidates))
        return bowl(candidates)

    history = optimise.search(name, SPACE, 16, 4, 3, evaluate)
    assert len(history) == 16 == sum(batches)
    assert batches == ([8, 8] if name == "de" else [4, 4, 4, 4])
    for gains, value in history:
        for k, (low, high) in SPACE.bounds.items():
            assert low * (1 - 1e-9) <= gains[k] <= high * (1 + 1e-9)
        assert value == pytest.approx(bowl([gains])[0])
    assert optimise.search(name, SPACE, 16, 4, 3, bowl) == history
    assert optimise.search(name, SPACE, 16, 4, 4, bowl) != history
    best = optimise.best_of(history)
    assert best["objective"] == min(v for _, v in history)
    assert history[best["trial"]] == (best["gains"], best["objective"])


def test_a_budget_is_a_square_for_the_grid_and_whole_generations_for_de():
    def refused(optimizer, trials):
        return optimise.trials_refused(optimizer, "T3Controller", trials)
    assert refused("tpe", 16) is refused("cmaes", 4) is refused("de", 64) is None
    assert "needs a square number" in refused("tpe", 20)
    assert "needs a square number" in refused("cmaes", 1)
    assert refused("de", 36) == ("--trials 36: differential evolution runs whole generations "
                                 "of 8, two at least, and the grid a square: 16, 64, 144, "
                                 "256, ...")
    with pytest.raises(ValueError, match="at least 16 trials"):
        optimise.search("de", SPACE, 15, 4, 0, bowl)
    # 20 trials are two whole generations of 8 and no more
    assert len(optimise.search("de", SPACE, 20, 4, 0, bowl)) == 16


def test_a_failed_or_wild_run_counts_the_penalty():
    assert optimise.late_error({"ended": "completed", "late_max_abs_e": 0.05}) == 0.05
    for result in ({"ended": "error: FMU plant: ... at t = 3 s"}, {},
                   {"ended": "completed", "late_max_abs_e": float("nan")},
                   {"ended": "completed", "late_max_abs_e": 1e6}):
        assert optimise.late_error(result) == optimise.PENALTY


def test_the_training_and_held_out_plants_are_disjoint_draws_of_one_seed():
    plants = optimise.PlantSets.draw(5, 3, 2)
    assert len(plants.training) == 3 and len(plants.heldout) == 2
    every = plants.training + plants.heldout
    assert all(a != b for i, a in enumerate(every) for b in every[i + 1:])
    assert optimise.PlantSets.draw(5, 3, 2) == plants
    assert optimise.PlantSets.draw(5, 3, 2).training[0] == montecarlo.cases(
        5, 5, ["T3Controller"])[0].params["settings"]


@pytest.mark.slow
def test_the_command_tunes_validates_resumes_and_writes_a_file_cosim_runs(tmp_path, dist):
    out = tmp_path / "tuned"
    env = {**__import__("os").environ, FMU_FOLDER_VARIABLE: str(dist)}
    command = harness_command("tune", "--optimizer", "tpe", "--trials", "4", "--batch", "2",
                              "--train", "2", "--heldout", "1", "--stop", "1", "--workers", "2",
                              "--no-progress", "--out", out)
    r = subprocess.run(command, capture_output=True, text=True, timeout=900, env=env)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    report = json.loads((out / "tuning_tpe.json").read_text())
    assert len(report["optimizer"]["history"]) == 4
    assert report["grid"]["points_per_gain"] == 2 and len(report["grid"]["history"]) == 4
    assert report["optimizer"]["simulations"] == report["grid"]["simulations"] == 8
    # each candidate met twice (the defaults are a corner of the grid) is simulated once
    def distinct(*gains):
        return len({json.dumps(g, sort_keys=True) for g in gains})
    training = distinct(*(h["gains"] for part in ("optimizer", "grid")
                          for h in report[part]["history"]), report["defaults"]["gains"])
    heldout = distinct(report["optimizer"]["best"]["gains"], report["grid"]["best"]["gains"],
                       report["defaults"]["gains"])
    assert report["simulations_run"] == 2 * training + heldout
    with open(out / "tune_cases.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * training + heldout and all(row["status"] == "ok" for row in rows)
    best = report["optimizer"]["best"]
    mine = [json.loads(row["result"]) for row in rows
            if json.loads(row["params"]).get("gains") == best["gains"]
            and row["key"].startswith("train/")]
    assert len(mine) == 2
    assert best["objective"] == max(optimise.late_error(result) for result in mine)
    parameters = out / "tuned_T3Controller.toml"
    assert tomllib.loads(parameters.read_text()) == {"parameters": {"controller": best["gains"]}}
    assert read_set_file(parameters) == {("controller", k): v for k, v in best["gains"].items()}
    assert (out / "tuning_tpe.png").stat().st_size > 0

    again = subprocess.run(command + ["--resume"], capture_output=True, text=True,
                           timeout=900, env=env)
    assert again.returncode == 0, again.stderr[-3000:]
    resumed = json.loads((out / "tuning_tpe.json").read_text())
    assert resumed["simulations_run"] == 0 and resumed["optimizer"] == report["optimizer"]

    run = cosim_in_process("--stop", "0.1", "--no-plots", "--out", tmp_path / "cosim",
                           "--set-file", parameters)
    assert run.returncode == 0, run.stderr[-3000:]
    settings = json.loads((tmp_path / "cosim" / "metrics.json").read_text())["settings"]
    assert settings == {f"controller.{k}": v for k, v in best["gains"].items()}


@pytest.mark.parametrize("args, said", [
    (["--optimizer", "de", "--trials", "9"], "--trials 9: differential evolution runs whole"),
    (["--optimizer", "tpe", "--trials", "10"], "--trials 10: the grid beside the optimiser"),
    (["--optimizer", "tpe", "--train", "0"], "--train must be at least 1"),
    (["--optimizer", "nelder-mead"], "argument --optimizer: invalid choice"),
    (["--optimizer", "tpe", "--span", "1.5", "3"], "--span 1.5 3: LOW below 1 and HIGH above"),
    (["--span", "0.1", "10"], "--span is an option of --optimizer"),
])
def test_the_command_refuses_a_bad_budget_before_anything_runs(tmp_path, args, said):
    r = run_harness("tune", *args, "--out", tmp_path / "out", timeout=120)
    assert r.returncode == 2 and said in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
