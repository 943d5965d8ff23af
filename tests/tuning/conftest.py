"""Fixtures for the tuning tests: short scenarios that fly in well under a second."""

import dataclasses
from importlib import resources
from pathlib import Path

import pytest

from coland.harness.scenario import Scenario, load_scenario

LOW_HEIGHTS_M = (40.0, 30.0, 35.0)  # scenario1's geometry from low heights: lands in ~25 s


def low_scenario() -> Scenario:
    """scenario1 with the agents 40 / 30 / 35 m high and a 30 s limit: every agent lands.

    Its consensus is gentle (0.02 /s, not the shipped 0.1 /s), so the followers track their
    reference closely and the hand-tuned vector stays inside Table 2's state rows.
    """
    sc = load_scenario("scenario1")
    agents = tuple(dataclasses.replace(a, altitude_m=h)
                   for a, h in zip(sc.agents, LOW_HEIGHTS_M, strict=True))
    gentle = dataclasses.replace(sc.coordination, k_consensus_ps=0.02)
    return sc.replace(name="scenario1_low", agents=agents, duration_s=30.0, coordination=gentle)


@pytest.fixture
def low() -> Scenario:
    return low_scenario()


@pytest.fixture
def short_file(tmp_path: Path) -> Path:
    """scenario1 cut to 20 s as a TOML file (nobody lands: time_limit)."""
    text = resources.files("coland.scenarios").joinpath("scenario1.v1.toml").read_text()
    assert text.count("duration_s = 320.0") == 1, "test setup: scenario1's duration line"
    path = tmp_path / "short.toml"
    path.write_text(text.replace("duration_s = 320.0", "duration_s = 20.0"))
    return path


@pytest.fixture
def quick_connect(monkeypatch):
    """A 1 s Dask connect timeout (an unreachable scheduler fails fast)."""
    from coland.tuning import executors

    monkeypatch.setattr(executors.DaskExecutor, "CONNECT_TIMEOUT_S", 1.0)


@pytest.fixture
def dying_executor(tmp_path):
    """``dying_executor(kind, plan)``: a 2-worker ``"pool"`` or ``"dask"`` (LocalCluster)
    executor whose worker process exits while flying evaluation ``i`` (running number over its
    ``map`` calls) on its first ``plan[i]`` attempts (:mod:`worker_faults`); closed at the end
    of the test."""
    from worker_faults import DyingDask, DyingPool

    made = []

    def make(kind, plan, workers=2):
        ex = DyingPool(workers) if kind == "pool" else DyingDask("local", workers)
        ex.plan_deaths(plan, tmp_path / f"attempts-{len(made)}")
        made.append(ex)
        return ex

    yield make
    for ex in made:
        ex.close()


def cli_entry(argv, capsys):
    """Run ``coland`` in process: (exit code, stdout, stderr)."""
    from coland.cli import main as cli

    with pytest.raises(SystemExit) as info:
        cli.entry(argv)
    cap = capsys.readouterr()
    return info.value.code, cap.out, cap.err
