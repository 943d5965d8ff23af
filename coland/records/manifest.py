"""``manifest.json``: everything that re-flies a run.

The fully resolved scenario (every field of every component, defaults included), where it came
from (``scenario1.v1``, a file, Python), the fuzzy parameter vector with the name of the shipped
set it came from and its content hash, the aircraft file with its hash, the versions of coland,
JSBSim, numpy, pandas and Python, the git commit, the wall time, each agent's outcome and trim
point, and every actuator fault with the tick and time it struck (``faults``).
:func:`scenario_of_manifest` reads the scenario back; flown again at the same code version it
gives byte-identical telemetry (``tests/harness/test_refly.py``).
"""

from __future__ import annotations

import functools
import hashlib
import platform
import subprocess
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import jsbsim
import numpy as np
import pandas as pd

from coland import __version__
from coland.controllers.fuzzy import spec
from coland.harness.fdm import aircraft_file
from coland.harness.scenario import Scenario, ScenarioError, scenario_from_dict
from coland.harness.simulator import Outcome
from coland.records.files import read_json_file


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def build_manifest(sc: Scenario, outcome: Outcome, wall_s: float,
                   source: str = "") -> dict[str, Any]:
    """The manifest of a flight of ``sc`` that ended with ``outcome``."""
    fz = sc.controller.fuzzy
    xml = aircraft_file(sc.aircraft)
    return {
        "coland_version": __version__,
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "scenario": sc.to_dict(),
        "scenario_source": source,
        "seed": sc.seed,
        "params": {"name": fz.params_name, "sha256": fz.sha256,
                   "flown": sc.controller.longitudinal == "fuzzy",
                   "values": dict(zip(spec.NAMES, fz.vector.tolist(), strict=True))},
        "aircraft": {"name": sc.aircraft, "file": f"coland/aircraft/{sc.aircraft}/{xml.name}",
                     "sha256": file_sha256(xml)},
        "versions": {"coland": __version__, "jsbsim": jsbsim.__version__,
                     "numpy": np.__version__, "pandas": pd.__version__,
                     "python": platform.python_version()},
        "git_commit": _git_commit(),
        "wall_time_s": round(wall_s, 3),
        "termination": dict(zip(sc.agent_ids, outcome.termination, strict=True)),
        "end_time_s": {a: t * sc.dt_s for a, t in zip(sc.agent_ids, outcome.end_tick,
                                                       strict=True)},
        "trim": {a: tp._asdict() for a, tp in zip(sc.agent_ids, outcome.trims, strict=True)},
        "faults": _faults(sc, outcome),
    }


def _faults(sc: Scenario, outcome: Outcome) -> list[dict[str, Any]]:
    """Every ``[[faults]]`` entry with the tick and time it struck (None: it never struck)."""
    ticks = outcome.fault_ticks or [None] * len(sc.faults)
    return [{"agent": f.agent, "actuator": f.actuator, "kind": f.kind, "struck_tick": t,
             "struck_time_s": None if t is None else t * sc.dt_s}
            for f, t in zip(sc.faults, ticks, strict=True)]


def read_manifest(path: Path) -> dict[str, Any]:
    """The JSON object of a manifest file; ScenarioError (one line) when it is not one."""
    doc = read_json_file(Path(path), "manifest file", "a run's manifest.json", ScenarioError)
    if not isinstance(doc, dict) or not isinstance(doc.get("scenario"), dict):
        raise ScenarioError(f"{path}: expected an object with a 'scenario' object, found none")
    return doc


def scenario_of_manifest(path: Path) -> Scenario:
    """The scenario a run was flown with, from its manifest (validated as a scenario file is).

    The aircraft file must still have the hash the run recorded, else the run would not fly
    again as it did: that is an error naming both hashes.
    """
    doc = read_manifest(path)
    sc = scenario_from_dict(doc["scenario"], source=f"{path}: scenario", resolved=True)
    recorded = (doc.get("aircraft") or {}).get("sha256")
    if recorded:
        now = file_sha256(aircraft_file(sc.aircraft))
        if now != recorded:
            raise ScenarioError(f"{path}: aircraft.sha256: the run flew {sc.aircraft} with file "
                                f"hash {recorded}, the installed file has {now}")
    return sc


@functools.cache
def _git_commit() -> str | None:
    """The git commit of the coland source, once per process (None outside a checkout)."""
    here = Path(__file__).resolve().parent
    try:
        res = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() or None if res.returncode == 0 else None
