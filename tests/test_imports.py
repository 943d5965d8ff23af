"""The house's import rules, checked in fresh interpreters and by import-linter.

* ``import coland.controllers`` (and every controller module) loads neither jsbsim, pandas nor
  matplotlib: a controller is a function of arrays.
* ``import coland`` imports nothing heavy: the Python API is loaded on first use.
* Importing a package reads no data file and sets no environment variable (the byte-code and
  numba caches under ``__pycache__``, and numba reading the sources it compiles, are theirs).
* The import-linter contracts in pyproject.toml (layers, no cycles at any depth) hold.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("jsbsim", "pandas", "matplotlib")


def _fresh(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True, env={**os.environ, "PYTHONHASHSEED": "0"})
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("module", [
    "coland", "coland.controllers", "coland.controllers.pid", "coland.controllers.coordination",
    "coland.controllers.fuzzy.allocator", "coland.controllers.fuzzy.config",
    "coland.controllers.fuzzy.spec",
])
def test_controllers_load_no_jsbsim_pandas_or_matplotlib(module):
    got = _fresh(f"import sys, json, {module}\n"
                 f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))")
    assert got == [], f"import {module} loaded {got}"


def test_import_reads_no_file_and_sets_no_environment_variable():
    code = """
import builtins, io, json, os, pathlib, sys
opened = []
real_open, real_io_open = builtins.open, io.open
def spy(file, *a, **k):
    opened.append(str(file))
    return real_open(file, *a, **k)
builtins.open = io.open = spy
real_read_text = pathlib.Path.read_text
def spy_text(self, *a, **k):
    opened.append(str(self))
    return real_read_text(self, *a, **k)
pathlib.Path.read_text = spy_text
env = dict(os.environ)
import coland, coland.controllers, coland.harness.scenario, coland.harness.simulator
import coland.api, coland.cli.main, coland.tuning.optimize, coland.plots.flight
# numba reads our sources and its caches (__pycache__); coland's own data files are the point
pkg = os.path.dirname(coland.__file__)
ours = [f for f in opened
        if f.startswith(pkg) and "__pycache__" not in f and not f.endswith(".py")]
changed = sorted(k for k in set(env) | set(os.environ) if env.get(k) != os.environ.get(k))
print(json.dumps({"files": ours, "env": changed}))
"""
    got = _fresh(code)
    assert got["files"] == [], f"files read at import: {got['files']}"
    assert got["env"] == [], f"environment variables set at import: {got['env']}"


def test_import_linter_contracts_hold():
    exe = Path(sys.executable).with_name("lint-imports")
    res = subprocess.run([str(exe)], capture_output=True, text=True, cwd=ROOT, timeout=300,
                         check=False)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
