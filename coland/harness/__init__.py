"""Simulation side of coland: scenarios, FDM wrapper, lockstep fleet, telemetry, metrics, CLI."""
