"""Fixtures for the tuning tests: short scenarios that fly in well under a second."""

from importlib import resources
from pathlib import Path

import pytest
from tuning_support import low_scenario

from coland.harness.scenario import Scenario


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
