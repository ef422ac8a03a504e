"""Gain tuning by optimisation, on Dask: an established optimiser searches a controller's two
main gains for the smallest worst late error over a training set of random plants, the result
is checked on a held-out set, and the grid search runs beside it with the same number of
simulations.  Command: ``t3nwr tune --optimizer NAME`` (docs/distributed.md).

The plants are the Monte Carlo study's (harness/studies/montecarlo.py): its loop with a sensor
and its distributions; the training set and the held-out set are disjoint children of one
seed.  The searched gains are those of the grid search behind the defaults
(harness/studies/searched_gains.py, FIRST_CUT), over the grid's span (first cut x 0.4 to x 2.5, or
another: ``--span``), on a log scale.

A candidate's objective is the largest, over the training plants, of the late max |e| (after
10 s, or the second half of a shorter run); a run that fails or ends early counts PENALTY,
and so does any larger error (the objective stays finite for the optimisers).

The optimisers (OPTIMIZERS) propose candidates in batches of `batch`; a batch's simulations
run on the cluster together, and the next batch is proposed from all results before it.
With a seed, the candidates do not depend on the number of workers or on the order in which
results arrive, so a study stopped and resumed proposes the same candidates, and the
simulations it logged (DIR/tune_cases.csv, keyed by the candidate's gains) are not run again.

* ``tpe``: Optuna's tree-structured Parzen estimator; its first batch is random
  (n_startup_trials = batch), and the candidates of one batch are kept apart by its
  constant liar.
* ``cmaes``: Optuna's CMA-ES, one generation per batch (popsize = batch), started at the centre
  of the log span, which is the first cut.  Its first batch is random: Optuna's CMA-ES learns
  the search space from a completed trial, and draws the trials before one at random.
* ``de``: scipy's differential evolution, one generation of 4 x 2 candidates per batch
  (``updating="deferred"``, no polishing, no early stop): the budget is whole generations.
"""
import itertools
import math
from dataclasses import dataclass

import numpy as np

from harness.core.extras import requires
from harness.studies import engine_choice, montecarlo, searched_gains, success_rates
from harness.studies.cluster import Case, run_cases

with requires("studies", "the tuning"):
    from tqdm import tqdm

OPTIMIZERS = ("tpe", "cmaes", "de")
PENALTY = 10.0          # the objective of a failed run, and the most any run counts
DE_POPSIZE = 4          # scipy's popsize: 4 x (number of gains) candidates per generation
# the first cut's factors: the grid search's
SPAN = (min(searched_gains.SPREAD), max(searched_gains.SPREAD))


@dataclass(frozen=True)
class Space:
    """The searched gains of a controller: {gain: (low, high)}, searched on a log scale."""

    controller: str
    bounds: dict

    @classmethod
    def of(cls, controller, span=SPAN):
        """The grid search's gains for `controller`, each from its first cut times span[0]
        to times span[1] (default: the grid search's span)."""
        low, high = span
        if not 0 < low < 1 < high:
            raise ValueError(f"span {low:g} to {high:g}: it must run from below 1 to above 1, "
                             "about the first cut")
        centres = searched_gains.FIRST_CUT[controller][1]
        return cls(controller, {name: (c * low, c * high) for name, c in centres.items()})

    def grid(self, points):
        """The points x points candidates, geometrically spaced over each span."""
        axes = [np.geomspace(low, high, points) for low, high in self.bounds.values()]
        return [dict(zip(self.bounds, values)) for values in itertools.product(*axes)]


@dataclass(frozen=True)
class PlantSets:
    """The random plants of a tuning: each a Monte Carlo draw ([fmu, variable, value] lists)."""

    training: list
    heldout: list

    @classmethod
    def draw(cls, seed, training, heldout):
        """`training` then `heldout` plants, from the children of `seed`."""
        draws = [montecarlo.draw(s) for s in
                 np.random.SeedSequence(seed).spawn(training + heldout)]
        return cls(draws[:training], draws[training:])


def rounded(gains):
    """Gains to 12 significant digits: the values run, and their key in the log."""
    return {name: float(f"{value:.12g}") for name, value in gains.items()}


def late_error(result):
    """A simulation's share of the objective: its late max |e|, PENALTY when it failed."""
    value = result.get("late_max_abs_e") if result.get("ended") == "completed" else None
    if value is None or not math.isfinite(value):
        return PENALTY
    return min(float(value), PENALTY)


class Evaluator:
    """The objective of candidates, each one simulation per plant on the cluster, logged.

    Parameters
    ----------
    client : distributed.Client
        The cluster.
    log : harness.studies.cluster.CaseLog
        Where each simulation is written as it ends; those in it are not run again.
    controller : str
        The controller's model name.
    stop : float
        Each simulation's stop time [s].
    progress : bool
        Show a progress bar: the simulations done, those found in the log included.
    engine : str
        What runs each simulation (harness/studies/engine_choice.py).
    """

    def __init__(self, client, log, controller, stop, progress=False,
                 engine=engine_choice.DEFAULT):
        self.client, self.log, self.controller = client, log, controller
        self.stop, self.engine = stop, engine
        self.progress = tqdm(unit="simulation", disable=not progress)
        self.simulations = 0            # run here: not found in the log

    def cases(self, gains, plants, label):
        """The simulations of one candidate on each plant of a set."""
        extra = [["controller", name, value] for name, value in gains.items()]
        key = searched_gains.gains_key(gains)
        return [Case(engine_choice.keyed(f"{label}/{self.controller}/{key}/{i}", self.engine),
                     engine_choice.with_engine(
                         {"controller": self.controller, "sample": i, "gains": gains,
                          "settings": plant + extra, "stop": self.stop}, self.engine))
                for i, plant in enumerate(plants)]

    def results(self, candidates, plants, label):
        """Each candidate's simulation results, one per plant."""
        per_candidate = [self.cases(rounded(g), plants, label) for g in candidates]
        every = {case.key: case for cases in per_candidate for case in cases}
        self.simulations += sum(key not in self.log.done for key in every)
        rows = {row["key"]: row for row in run_cases(self.client, montecarlo.run_draw,
                                                     list(every.values()), self.log,
                                                     self.progress)}
        return [[rows[case.key]["result"] if rows[case.key]["status"] == "ok" else {}
                 for case in cases] for cases in per_candidate]

    def objectives(self, candidates, plants, label="train"):
        """The worst late error of each candidate over the plants."""
        return [max(late_error(r) for r in results)
                for results in self.results(candidates, plants, label)]

    def validation(self, gains, plants):
        """A candidate on the held-out plants: worst late error, successes, cases."""
        results = self.results([gains], plants, "heldout")[0]
        errors = [late_error(r) for r in results]
        wins = sum(bool(r.get("success")) for r in results)
        return {"worst_late_max_abs_e": max(errors), "successes": wins, "cases": len(results),
                "success_rate_95": list(success_rates.wilson(wins, len(results)))}


def optuna_search(name, space, trials, batch, seed, evaluate):
    """Optuna's TPE or CMA-ES in batches; returns [(gains, objective)] in proposal order."""
    with requires("studies", f"--optimizer {name}"):
        import optuna
        if name == "cmaes":
            import cmaes  # noqa: F401 -- Optuna's CMA-ES sampler imports it when it samples

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if name == "tpe":
        sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=batch,
                                             constant_liar=True)
    else:
        sampler = optuna.samplers.CmaEsSampler(seed=seed, popsize=batch, n_startup_trials=0,
                                               warn_independent_sampling=False)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    distributions = {gain: optuna.distributions.FloatDistribution(low, high, log=True)
                     for gain, (low, high) in space.bounds.items()}
    history = []
    while len(history) < trials:
        asked = [study.ask(distributions) for _ in range(min(batch, trials - len(history)))]
        candidates = [rounded(trial.params) for trial in asked]
        for trial, gains, value in zip(asked, candidates, evaluate(candidates)):
            study.tell(trial, value)
            history.append((gains, value))
    return history


def trials_refused(optimizer, controller, trials):
    """Why `trials` is not a budget of `optimizer` on `controller`'s gains, or None: the grid
    beside it needs a square (n x n candidates, n >= 2), and differential evolution whole
    generations, two at least."""
    side = math.isqrt(trials)
    if side < 2 or side * side != trials:
        return (f"--trials {trials}: the grid beside the optimiser needs a square number, "
                "4, 9, 16, 25, ...")
    generation = DE_POPSIZE * len(Space.of(controller).bounds)
    if optimizer == "de" and (trials % generation or trials < 2 * generation):
        fits = [n * n for n in range(2, 100)
                if (n * n) % generation == 0 and n * n >= 2 * generation][:4]
        return (f"--trials {trials}: differential evolution runs whole generations of "
                f"{generation}, two at least, and the grid a square: "
                f"{', '.join(map(str, fits))}, ...")
    return None


def de_search(space, trials, seed, evaluate):
    """scipy's differential evolution on the log of the gains, whole generations within the
    budget; returns [(gains, objective)] in proposal order."""
    from scipy.optimize import differential_evolution

    names = list(space.bounds)
    generation = DE_POPSIZE * len(names)
    if trials < 2 * generation:
        raise ValueError(f"--optimizer de needs at least {2 * generation} trials "
                         f"(two generations of {generation})")
    history = []

    def evaluate_generation(_function, population):
        candidates = [rounded(dict(zip(names, np.exp(x)))) for x in population]
        values = evaluate(candidates)
        history.extend(zip(candidates, values))
        return values

    differential_evolution(
        lambda x: PENALTY, [(math.log(lo), math.log(hi)) for lo, hi in space.bounds.values()],
        popsize=DE_POPSIZE, maxiter=trials // generation - 1, seed=seed, tol=0.0, atol=-1.0,
        polish=False, updating="deferred", workers=evaluate_generation, init="latinhypercube")
    return history


def search(name, space, trials, batch, seed, evaluate):
    """The proposals of optimiser `name` and their objectives: [(gains, objective)]."""
    if name == "de":
        return de_search(space, trials, seed, evaluate)
    if name in ("tpe", "cmaes"):
        return optuna_search(name, space, trials, batch, seed, evaluate)
    raise ValueError(f"optimizer {name!r}: not one of {', '.join(OPTIMIZERS)}")


def best_of(history):
    """The first candidate of the least objective, with it and when it was found."""
    index = min(range(len(history)), key=lambda i: history[i][1])
    gains, value = history[index]
    return {"gains": gains, "objective": value, "trial": index}


@dataclass(frozen=True)
class Tuning:
    """What a tuning is asked: the optimiser, controller, budget and plants."""

    optimizer: str
    controller: str = "T3Controller"
    trials: int = 16
    batch: int = 4
    training: int = 8
    heldout: int = 8
    seed: int = 0
    stop: float = 20.0
    span: tuple = SPAN
    engine: str = engine_choice.DEFAULT


def run_tuning(tuning, client, log, progress=False):
    """The optimiser's search, the grid at the same budget, and both winners and the defaults
    on the held-out plants; returns the report as a dict."""
    space = Space.of(tuning.controller, tuning.span)
    plants = PlantSets.draw(tuning.seed, tuning.training, tuning.heldout)
    evaluator = Evaluator(client, log, tuning.controller, tuning.stop, progress, tuning.engine)

    def evaluate(candidates):
        return evaluator.objectives(candidates, plants.training)

    with evaluator.progress:
        return tuning_report(tuning, space, plants, evaluator, evaluate)


def tuning_report(tuning, space, plants, evaluator, evaluate):
    """run_tuning's searches and checks, through `evaluate` (the training objective)."""
    history = search(tuning.optimizer, space, tuning.trials, tuning.batch, tuning.seed,
                     evaluate)
    points = math.isqrt(len(history))
    grid = space.grid(points)
    grid_history = list(zip([rounded(g) for g in grid], evaluate(grid)))
    best, grid_best = best_of(history), best_of(grid_history)
    defaults = searched_gains.defaults(tuning.controller)
    return {
        "tuning": tuning.__dict__, "bounds": space.bounds,
        "optimizer": {"history": [{"gains": g, "objective": v} for g, v in history],
                      "best": best, "simulations": len(history) * tuning.training,
                      "heldout": evaluator.validation(best["gains"], plants.heldout)},
        "grid": {"points_per_gain": points,
                 "history": [{"gains": g, "objective": v} for g, v in grid_history],
                 "best": grid_best, "simulations": len(grid_history) * tuning.training,
                 "heldout": evaluator.validation(grid_best["gains"], plants.heldout)},
        "defaults": {"gains": defaults,
                     "objective": evaluate([defaults])[0],
                     "heldout": evaluator.validation(rounded(defaults), plants.heldout)},
        "simulations_run": evaluator.simulations}


def parameter_file(report):
    """The tuned gains as a parameter file of ``cosim.py --set-file`` (a TOML
    ``[parameters.controller]`` table, as in a system file)."""
    t, best = report["tuning"], report["optimizer"]["best"]
    held = report["optimizer"]["heldout"]
    lines = [f"# {t['controller']} gains tuned by t3nwr tune --optimizer {t['optimizer']}"
             f" (seed {t['seed']}, {t['trials']} trials on {t['training']} plants)",
             f"# worst late max |e|: {best['objective']:.4g} on the training plants, "
             f"{held['worst_late_max_abs_e']:.4g} on {held['cases']} held-out plants",
             f"# use: python harness/cosim.py --controller {t['controller']} --set-file FILE",
             "[parameters.controller]"]
    lines += [f"{name} = {value!r}" for name, value in best["gains"].items()]
    return "\n".join(lines) + "\n"


def report_table(report):
    """The optimiser, the grid and the defaults side by side, as Markdown."""
    lines = ["| search | simulations | best gains | worst late error, training | held-out: "
             "worst late error | held-out successes |", "|" + " --- |" * 6]
    rows = (("optimizer " + report["tuning"]["optimizer"], report["optimizer"]),
            (f"grid {report['grid']['points_per_gain']} x {report['grid']['points_per_gain']}",
             report["grid"]),
            ("defaults", {**report["defaults"], "best": report["defaults"], "simulations": 0}))
    for label, part in rows:
        best, held = part["best"], part["heldout"]
        gains = ", ".join(f"{k} = {v:.4g}" for k, v in best["gains"].items())
        lines.append(f"| {label} | {part['simulations']} | {gains} | {best['objective']:.4g} | "
                     f"{held['worst_late_max_abs_e']:.4g} | {held['successes']}/{held['cases']} |")
    return "\n".join(lines)


def plot_progress(report, path):
    """The best objective so far against the simulations run, optimiser and grid."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    per = report["tuning"]["training"]
    for label, part in (("optimizer " + report["tuning"]["optimizer"], report["optimizer"]),
                        ("grid", report["grid"])):
        values = np.minimum.accumulate([h["objective"] for h in part["history"]])
        ax.step(per * np.arange(1, len(values) + 1), values, where="post", label=label)
    ax.set(yscale="log", xlabel="simulations", ylabel="best worst-late-error so far",
           title=f"Tuning {report['tuning']['controller']}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
