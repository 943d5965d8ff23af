"""Flights shared by the whole test session: each shipped scenario is flown once, in full, and
every test that only reads its result uses this flight (the simulation is deterministic, so a
shared flight is the same as a fresh one)."""

from __future__ import annotations

import functools

import pytest


class ShippedFlights:
    """``flights["scenario1"]``: the :class:`coland.api.Flight` of a shipped scenario, flown on
    first use and kept for the session."""

    @functools.cache  # noqa: B019 - one instance per session
    def __getitem__(self, name: str):
        from coland.api import simulate

        return simulate(name)


@pytest.fixture(scope="session")
def shipped_flights() -> ShippedFlights:
    return ShippedFlights()
