"""A first population that starts from shipped vectors (``--initial``; algorithm.SeededSampling).

The given rows must be the first population's first rows exactly (NSGA-II then keeps them
unless something dominates them), the rest uniform random from the run's seed, and the rows are
part of the run's record: a resume rebuilds the same first population, also before the first
generation.
"""

import json

import numpy as np
import pytest
from pymoo.core.problem import Problem
from tuning_support import cli_entry

from coland.controllers.fuzzy import spec
from coland.harness.scenario import load_scenario
from coland.tuning import history as hist
from coland.tuning.algorithm import OptimizeError, SeededSampling, Settings, make_algorithm
from coland.tuning.optimize import load_algorithm, optimize
from coland.tuning.problem_spec import PAPER, ProblemError, ProblemSpec, initial_x


class _Box(Problem):
    def __init__(self):
        super().__init__(n_var=10, n_obj=1, xl=spec.LOWER, xu=spec.UPPER)


def test_seeded_sampling_puts_the_rows_first_and_fills_with_seeded_uniform_rows():
    rows = np.vstack([spec.HAND_TUNED, spec.TUNED])
    a = SeededSampling(rows).do(_Box(), 6, random_state=np.random.default_rng(5)).get("X")
    b = SeededSampling(rows).do(_Box(), 6, random_state=np.random.default_rng(5)).get("X")
    assert a.shape == (6, 10) and np.array_equal(a[:2], rows)
    assert np.array_equal(a, b), "same seed, same population"
    assert np.all((a[2:] >= spec.LOWER) & (a[2:] <= spec.UPPER))
    assert len({tuple(r) for r in a}) == 6


def test_initial_x_takes_the_shipped_fuzzy_vectors_and_the_scenario_fields(low):
    sp = ProblemSpec(decision="extended")
    x = initial_x(sp, low, ["tuned", "hand-tuned"])
    assert x.shape == (2, 14)
    assert np.array_equal(x[0, :10], spec.TUNED) and np.array_equal(x[1, :10], spec.HAND_TUNED)
    fields = [low.controller.fuzzy.k_q_s, low.controller.fuzzy.k_h_degpm,
              low.coordination.gamma_lead_s, low.controller.fuzzy.tvc_ref_thrust_n]
    assert x[0, 10:].tolist() == fields == x[1, 10:].tolist()
    # tuned2 comes with the gains it was tuned with, whatever the scenario's
    v2 = load_scenario("scenario1.v2")
    t2 = initial_x(sp, v2, ["tuned2", "tuned"])
    own = spec.shipped_scenario_fields("tuned2")
    assert t2[0, 10:].tolist() == [own[".".join(v.path)] for v in sp.extras]
    assert t2[1, 10:].tolist() == [0.5, 0.3, 1.0, 120.0], "tuned: scenario1.v2's pinned gains"
    assert initial_x(PAPER, low, []).shape == (0, 10)
    with pytest.raises(ProblemError, match=r"initial: unknown vector 'best'"):
        initial_x(PAPER, low, ["best"])
    with pytest.raises(ProblemError, match=r"initial: 'tuned' given twice"):
        initial_x(PAPER, low, ["tuned", "tuned"])


def test_more_rows_than_the_population_is_refused():
    with pytest.raises(OptimizeError, match=r"initial: 3 vectors for a population of 2"):
        make_algorithm(Settings(pop_size=2), np.zeros((3, 10)))


@pytest.fixture(scope="module")
def seeded(tmp_path_factory):
    from tuning_support import low_scenario

    out = tmp_path_factory.mktemp("initial") / "seeded"
    optimize([low_scenario()], Settings(pop_size=4, n_gen=1, seed=2), out, workers=1,
             progress=False, telemetry="none", initial=("hand-tuned", "tuned"))
    return out


def test_the_first_generation_flies_the_given_vectors_and_the_record_keeps_them(seeded):
    state = json.loads((seeded / hist.STATE).read_text())
    assert state["initial"]["names"] == ["hand-tuned", "tuned"]
    assert np.array_equal(np.array(state["initial"]["x"]), np.vstack([spec.HAND_TUNED,
                                                                      spec.TUNED]))
    h = hist.read_history(seeded / hist.HISTORY)
    x = h[[f"x_{n}" for n in spec.NAMES]].to_numpy()
    assert len(h) == 4 and np.array_equal(x[:2], np.vstack([spec.HAND_TUNED, spec.TUNED]))
    from tuning_support import low_scenario

    from coland.tuning.evaluation import evaluate_one

    ev = evaluate_one(spec.HAND_TUNED, [low_scenario()])
    assert h[["F_J1", "F_J2"]].iloc[0].tolist() == ev.F.tolist(), "row 0 is the hand-tuned"
    _, algo, done = load_algorithm(seeded)
    assert done == 1 and np.array_equal(algo.initialization.sampling.initial, x[:2])


def test_the_chosen_files_optimize_command_names_the_initial_vectors(seeded, capsys):
    from tuning_support import cli_entry as entry

    from coland.records.params import load_params

    code, _, err = entry(["pareto", str(seeded), "--choose", "--no-runs"], capsys)
    assert code == 0, err
    _, prov = load_params(seeded / "chosen_params.json")
    assert "--initial hand-tuned --initial tuned" in prov["optimize_command"]


def test_a_damaged_initial_record_refuses_the_resume_in_one_line(seeded, tmp_path):
    import shutil

    out = tmp_path / "bad"
    shutil.copytree(seeded, out)
    state = json.loads((out / hist.STATE).read_text())
    state["initial"]["x"] = [[1.0, 2.0]]
    (out / hist.STATE).write_text(json.dumps(state))
    with pytest.raises(OptimizeError, match=r"optimize.json: initial: expected rows of 10"):
        load_algorithm(out)


@pytest.mark.parametrize(("extra", "msg"), [
    (["--initial", "tuned", "--random-start"], "--random-start: cannot be given with --initial"),
    (["--initial", "tuned", "--initial", "tuned"], "--initial: 'tuned' given twice"),
    (["--initial", "best"], "'best' is not one of"),
])
def test_cli_initial_mistakes_are_one_line_and_exit_2(extra, msg, short_file, tmp_path, capsys):
    out = tmp_path / "o"
    code, _, err = cli_entry(["optimize", "--problem", "paper",
                              "--scenario", str(short_file), "--pop", "4", "--gens",
                              "1", "--out", str(out), "--no-progress", *extra], capsys)
    assert code == 2 and msg in err and not out.exists()


def test_cli_initial_is_refused_with_resume(seeded, capsys):
    code, _, err = cli_entry(["optimize", "--resume", str(seeded), "--initial", "tuned"], capsys)
    assert code == 2 and "--initial: cannot be given with --resume" in err
