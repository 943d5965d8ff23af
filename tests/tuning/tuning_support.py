"""Helpers the tuning tests import (``from tuning_support import ...``; conftest.py is for
fixtures, and importing it by name breaks as soon as another test folder has one)."""

import dataclasses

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



def cli_entry(argv, capsys):
    """Run ``coland`` in process: (exit code, stdout, stderr)."""
    from coland.cli import main as cli

    with pytest.raises(SystemExit) as info:
        cli.entry(argv)
    cap = capsys.readouterr()
    return info.value.code, cap.out, cap.err
