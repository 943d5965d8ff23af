"""A user's longitudinal controller ("bring your own controller").

Named in a scenario file (``[controller] longitudinal = "module:Class"`` with
``[controller.custom]`` as keyword arguments, the module found on ``sys.path``) or passed as an
instance from Python. Bad names and arguments fail through the real ``coland run`` with exit 2,
one line naming the file and the field, no traceback and no run folder; a good one flies, its
telemetry columns are logged, the instance and the file give byte-identical telemetry, and the
manifest records it and re-flies it.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coland.api import apply_overrides, run_scenario, simulate
from coland.harness.scenario import ScenarioError, load_scenario, read_source
from coland.harness.simulator import Simulator
from coland.records.rundir import partial_path

COLAND = Path(sys.executable).parent / "coland"
MODULE = "mini_ctl"  # written into tmp_path by the fixture; imported from sys.path
SHORT_S = 20.0

MODULE_TEXT = '''\
"""A user's controllers for the tests (only numpy and coland.controllers.signals)."""
import numpy as np

from coland.controllers import signals as sig


class Hold:
    """P on the flight-path error (γ command from the altitude error) with pitch damping."""

    TELEMETRY = ("mini_gamma_err_deg",)

    def __init__(self, kp=2.0, k_q_s=0.5, k_h_degpm=0.15):
        self.kp, self.k_q, self.k_h = float(kp), float(k_q_s), np.radians(k_h_degpm)
        self.steps = 0

    def reset(self, trim):
        self.trim_tvc = trim[:, sig.TVC].copy()
        self.err = np.zeros(len(trim))
        self.steps = 0

    def step(self, X, R, U, dt_s):
        corr = np.clip(self.k_h * (R[:, sig.H_REF] - X[:, sig.H]), -0.07, 0.07)
        self.err = R[:, sig.GAMMA_REF] + corr - X[:, sig.GAMMA]
        U[:, sig.ELEVATOR] = R[:, sig.ELEV_TRIM] - self.kp * self.err + self.k_q * X[:, sig.Q]
        U[:, sig.TVC] = self.trim_tvc
        self.steps += 1

    def telemetry(self):
        return np.degrees(self.err)[:, None]


class NotAController:
    """Has reset() but no step()."""

    def reset(self, trim):
        pass
'''

GAINS = {"kp": 1.5, "k_q_s": 0.4}


@pytest.fixture
def user_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """tmp_path holding the user's modules, on sys.path (and PYTHONPATH for subprocesses)."""
    (tmp_path / f"{MODULE}.py").write_text(MODULE_TEXT, encoding="utf-8")
    (tmp_path / "broken_ctl.py").write_text('raise RuntimeError("boom at import")\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in (MODULE, "broken_ctl"):  # the next test's tmp_path has its own copy
        sys.modules.pop(name, None)


def _scenario_file(folder: Path, longitudinal: str, custom: dict | None = None,
                   extra: str = "", name: str = "custom.toml") -> Path:
    """scenario1, SHORT_S long, flown by ``longitudinal`` with ``custom`` as its arguments."""
    text = read_source("scenario1")[0]
    for old, new in (('longitudinal = "fuzzy"', f"longitudinal = {json.dumps(longitudinal)}"),
                     ("duration_s = 320.0", f"duration_s = {SHORT_S}")):
        assert text.count(old) == 1, f"test setup: {old!r} occurs once in scenario1"
        text = text.replace(old, new)
    if longitudinal != "fuzzy":  # the fuzzy allocator's table would have no effect: an error
        text = re.sub(r"^\[controller\.fuzzy\]\n(?:[^\n\[]+\n)*", "", text, flags=re.M)
        assert not re.search(r"^\[controller\.fuzzy\]", text, flags=re.M), \
            "test setup: the [controller.fuzzy] table is removed"
    if custom:
        text += "\n[controller.custom]\n" + "".join(f"{k} = {json.dumps(v)}\n"
                                                   for k, v in custom.items())
    path = folder / name
    path.write_text(text + extra, encoding="utf-8")
    return path


def _coland(*args: str, cwd: Path, pythonpath: Path | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    return subprocess.run([str(COLAND), *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120, check=False)


# (longitudinal, [controller.custom], what the one error line must name besides the file)
BAD = [
    pytest.param("no_such_module_xyz:Hold", None,
                 ["controller.longitudinal", "cannot import module 'no_such_module_xyz'",
                  "ModuleNotFoundError"], id="module-not-found"),
    pytest.param("broken_ctl:Hold", None,
                 ["controller.longitudinal", "broken_ctl", "RuntimeError", "boom at import"],
                 id="module-raises-on-import"),
    pytest.param(f"{MODULE}:Missing", None,
                 ["controller.longitudinal", f"module '{MODULE}' has no class 'Missing'"],
                 id="class-not-in-module"),
    pytest.param(f"{MODULE}:NotAController", None,
                 ["controller.longitudinal", "not a controller", "no step()"],
                 id="not-a-controller"),
    pytest.param(f"{MODULE}:Hold", {"kp": 1.0, "bogus": 3},
                 ["controller.custom", f"{MODULE}:Hold(kp=1.0, bogus=3)", "TypeError", "bogus"],
                 id="constructor-rejects-arguments"),
    pytest.param("fuzzy", {"kp": 1.0},
                 ["controller.custom", "given, but longitudinal is 'fuzzy'"],
                 id="custom-with-fuzzy"),
    pytest.param(f"{MODULE}.Hold", None,
                 ["controller.longitudinal", "'package.module:ClassName'", f"{MODULE}.Hold"],
                 id="malformed-no-colon"),
    pytest.param(f"{MODULE}:Hold:extra", None,
                 ["controller.longitudinal", "'package.module:ClassName'"],
                 id="malformed-two-colons"),
]


@pytest.mark.parametrize(("longitudinal", "custom", "mentions"), BAD)
def test_bad_controller_exits_2_with_one_line_and_no_run_folder(user_dir: Path, longitudinal,
                                                                custom, mentions):
    path = _scenario_file(user_dir, longitudinal, custom, name="bad.toml")
    out = user_dir / "run"
    res = _coland("run", str(path), "--out", str(out), "--no-figures", cwd=user_dir,
                  pythonpath=user_dir)
    assert res.returncode == 2, f"exit 2 for {longitudinal}: {res.stdout}{res.stderr}"
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, f"one line on stderr: {res.stderr}"
    assert lines[0].startswith("coland: error: "), lines[0]
    for word in ["bad.toml", *mentions]:
        assert word in lines[0], f"the error names {word!r}: {lines[0]}"
    assert res.stdout == ""
    assert not out.exists() and not partial_path(out).exists(), "no run folder"
    assert not (user_dir / "runs").exists(), "nothing under the default runs root"


def test_bad_controller_from_python_raises_scenario_error_naming_the_scenario(user_dir):
    sc = load_scenario(_scenario_file(user_dir, f"{MODULE}:Missing"))
    with pytest.raises(ScenarioError, match=r"^scenario 'scenario1': controller\.longitudinal"):
        simulate(sc)
    with pytest.raises(ScenarioError, match="not a controller: it has no reset\\(\\) or step"):
        simulate(sc, controller=object())


def test_custom_controller_flies_in_process(user_dir: Path):
    path = _scenario_file(user_dir, f"{MODULE}:Hold", GAINS)
    sc = load_scenario(path)
    assert sc.controller.is_custom and sc.controller.custom == GAINS
    flight = simulate(path)
    assert {a.termination for a in flight.agents.values()} == {"time_limit"}, \
        "20 s of the approach: every agent still flying, none diverged"
    df = flight.telemetry
    assert df["time_s"].max() == pytest.approx(SHORT_S)
    assert "mini_gamma_err_deg" in df.columns, "the controller's TELEMETRY column is logged"
    assert df["mini_gamma_err_deg"].abs().max() < 5.0
    assert (df["tvc_deg"] == 0.0).all(), "Hold keeps the TVC at its trim (0)"
    assert (df["h_m"] - df["h_ref_m"]).abs().max() < 10.0, "it tracks the reference"
    # the elevator is Hold's law, not the fuzzy allocator's that scenario1 flies by default
    fuzzy = simulate(_scenario_file(user_dir, "fuzzy", name="fuzzy.toml"))
    assert not np.allclose(df["elevator_deg"], fuzzy.telemetry["elevator_deg"])


def test_instance_and_scenario_file_give_identical_telemetry(user_dir: Path):
    mod = importlib.import_module(MODULE)
    path = _scenario_file(user_dir, f"{MODULE}:Hold", GAINS)
    by_file = run_scenario(path, out=user_dir / "by_file", figures=False)
    ctl = mod.Hold(**GAINS)
    by_instance = run_scenario(_scenario_file(user_dir, "fuzzy", name="fuzzy.toml"),
                               controller=ctl, out=user_dir / "by_instance", figures=False)
    assert ctl.steps > 0, "the instance itself flew"
    assert by_instance.flight.controller_instance == f"{MODULE}:Hold"
    a = (user_dir / "by_file" / "telemetry.csv").read_bytes()
    b = (user_dir / "by_instance" / "telemetry.csv").read_bytes()
    assert a == b, "the same controller flies the same flight, named or passed"
    # simulate(sc, controller=obj) on the scenario object: the same again
    again = simulate(load_scenario(path), controller=mod.Hold(**GAINS))
    assert again.telemetry.equals(by_file.telemetry)


def test_manifest_records_the_controller_and_refly_is_byte_identical(user_dir: Path):
    path = _scenario_file(user_dir, f"{MODULE}:Hold", GAINS)
    run = run_scenario(path, out=user_dir / "run1", figures=False)
    manifest = json.loads((run.run_dir / "manifest.json").read_text())
    ctl = manifest["scenario"]["controller"]
    assert ctl["longitudinal"] == f"{MODULE}:Hold"
    assert ctl["custom"] == GAINS
    assert manifest["params"]["flown"] is False, "the fuzzy sets did not fly"
    assert "controller_instance" not in manifest

    res = _coland("run", str(run.run_dir / "manifest.json"), "--out", "run2", "--no-figures",
                  cwd=user_dir, pythonpath=user_dir)
    assert res.returncode == 0, res.stderr
    assert (user_dir / "run2" / "telemetry.csv").read_bytes() == \
        (run.run_dir / "telemetry.csv").read_bytes(), "re-flown from its manifest: same bytes"

    # without the module on the path the re-fly fails as a scenario file would
    res = _coland("run", str(run.run_dir / "manifest.json"), "--out", "run3", cwd=user_dir,
                  pythonpath=None)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr
    for word in ["manifest.json", "controller.longitudinal", f"'{MODULE}'"]:
        assert word in lines[0], lines[0]
    assert not (user_dir / "run3").exists()


def test_manifest_of_an_instance_flight_names_it_and_is_not_reflown_without_one(user_dir):
    mod = importlib.import_module(MODULE)
    run = run_scenario(_scenario_file(user_dir, "fuzzy"), controller=mod.Hold(**GAINS),
                       out=user_dir / "run1", figures=False)
    manifest = json.loads((run.run_dir / "manifest.json").read_text())
    assert manifest["controller_instance"] == f"{MODULE}:Hold"
    assert manifest["scenario_source"] == "python controller"
    assert manifest["params"]["flown"] is False, "the scenario names fuzzy, but Hold flew"

    res = _coland("run", str(run.run_dir / "manifest.json"), "--out", "run2", cwd=user_dir,
                  pythonpath=user_dir)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr
    assert "controller_instance" in lines[0] and f"{MODULE}:Hold" in lines[0]
    assert not (user_dir / "run2").exists()
    # given the instance again, it re-flies
    again = simulate(run.run_dir / "manifest.json", controller=mod.Hold(**GAINS))
    assert again.telemetry.equals(run.telemetry)


def test_builtin_override_drops_the_users_arguments(user_dir: Path):
    sc = load_scenario(_scenario_file(user_dir, f"{MODULE}:Hold", GAINS))
    pid = apply_overrides(sc, controller="pid").controller
    assert (pid.longitudinal, pid.custom) == ("pid", {})
    fz = apply_overrides(sc, params=sc.controller.fuzzy.vector).controller
    assert (fz.longitudinal, fz.custom) == ("fuzzy", {})
    other = apply_overrides(sc, controller=f"{MODULE}:Other").controller
    assert other.custom == GAINS, "another user's controller keeps the file's arguments"


def test_simulator_takes_an_instance_and_resets_it(user_dir: Path):
    mod = importlib.import_module(MODULE)
    ctl = mod.Hold(**GAINS)
    sc = load_scenario(_scenario_file(user_dir, "fuzzy")).replace(duration_s=2.0)
    sim = Simulator(sc, longitudinal=ctl)
    sim.run()
    first = sim.telemetry()
    n = ctl.steps
    sim.run()
    assert ctl.steps == n, "reset() started the instance again"
    assert sim.telemetry().equals(first)
