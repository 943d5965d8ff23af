"""The aerosonde_tvc aircraft: trim at the paper's IC, TVC sign and size, limits, coefficient
properties, determinism of reset, and a run in JSBSim's own program.

Sources, scaling and sign conventions: ``coland/aircraft/README.md``.
"""

from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from coland.aircraft.standalone import run_standalone
from coland.controllers import signals as sig
from coland.harness.fdm import (
    AIRCRAFT_ROOT,
    DEG,
    FT,
    LBF,
    SURFACE_LIMIT_RAD,
    Aircraft,
    new_fdm,
    write_ic,
)
from coland.harness.trim import trim_point

NAME = "aerosonde_tvc"
XML = AIRCRAFT_ROOT / "aircraft" / NAME / f"{NAME}.xml"
DT_S = 1.0 / 120.0
PAPER_IC = dict(altitude_m=510.0, ground_elevation_m=0.0, speed_mps=46.0, alpha_deg=8.2,
                theta_deg=5.2)
NOZZLE_ARM_M = 0.8  # nozzle 0.8 m aft of the CG (aircraft XML, <thruster><location>)
PAPER_ALPHA_DEG = 8.2
ALPHA_TOL_DEG = 0.3  # MASS_SCALE was calibrated to this band at 510 m (README, "Scaling")

PAPER_FORM = (
    "CD0", "CDalpha", "CDalpha2", "CDq", "CL0", "CLalpha", "CLq", "CLde",
    "CY0", "CYbeta", "CYp", "CYr", "CYda_alpha", "CYda", "CYdr_alpha", "CYdr",
    "Cm0", "Cmalpha", "Cmq", "Cmde",
    "Clalpha", "Clbeta", "Clp", "Clr", "Clda_alpha", "Clda", "Cldr_alpha", "Cldr",
    "Cnalpha", "Cnbeta", "Cnp", "Cnr", "Cnda_alpha", "Cnda", "Cndr_alpha", "Cndr",
)


def _fdm_at_paper_ic():
    fdm = new_fdm(NAME, DT_S)
    write_ic(fdm, **PAPER_IC)
    fdm.run_ic()
    return fdm


def _settle_actuators(fdm) -> None:
    """Let every FCS servo reach its command at once (trim status bypasses lag and rate limit)."""
    fdm.set_trim_status(True)
    fdm.run_ic()
    fdm.set_trim_status(False)


# --- trim --------------------------------------------------------------------------------------

@pytest.mark.parametrize("altitude_m", [460.0, 510.0, 560.0])
def test_trim_at_paper_ic(altitude_m):
    p = trim_point(NAME, altitude_m, 46.0, -3.0)
    assert abs(p.alpha_deg - PAPER_ALPHA_DEG) <= ALPHA_TOL_DEG, (
        f"trim alpha at {altitude_m} m, 46 m/s, gamma -3 deg is {p.alpha_deg:.3f} deg, "
        f"expected the paper's 8.2 +/- {ALPHA_TOL_DEG} deg")
    assert math.isclose(p.theta_deg - p.alpha_deg, -3.0, abs_tol=1e-6), (
        f"trim theta - alpha = {p.theta_deg - p.alpha_deg:.6f} deg should be the -3 deg glide")
    assert abs(p.elevator_deg) < 20.0, (
        f"trim elevator {p.elevator_deg:.3f} deg is outside the paper's +/-20 deg (Table 2)")
    assert 0.0 < p.throttle < 1.0, f"trim throttle {p.throttle:.4f} is not inside (0, 1)"
    assert math.isclose(p.thrust_n, 160.0 * p.throttle, rel_tol=1e-6), (
        f"trim thrust {p.thrust_n:.4f} N should be throttle x 160 N = {160 * p.throttle:.4f} N")


# --- TVC ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("delta_deg", [-20.0, -10.0, 0.0, 5.0, 10.0, 20.0])
def test_tvc_pitch_moment_sign_and_size(delta_deg):
    fdm = _fdm_at_paper_ic()
    fdm["propulsion/engine[0]/set-running"] = 1
    fdm["fcs/throttle-cmd-norm[0]"] = 0.5
    fdm["fcs/tvc-cmd-norm"] = delta_deg * DEG / SURFACE_LIMIT_RAD
    _settle_actuators(fdm)

    delta = fdm["propulsion/engine[0]/pitch-angle-rad"]
    assert math.isclose(delta, delta_deg * DEG, abs_tol=1e-9), (
        f"nozzle angle {delta / DEG:.6f} deg should equal the commanded {delta_deg} deg")
    assert fdm["fcs/tvc-pos-rad"] == delta, "fcs/tvc-pos-rad is the nozzle angle (same servo)"
    thrust_n = fdm["propulsion/engine[0]/thrust-lbs"] * LBF
    assert math.isclose(thrust_n, 80.0, rel_tol=1e-6), (
        f"throttle 0.5 should give 80 N (160 N max), got {thrust_n:.6f} N")

    moment_nm = fdm["moments/m-prop-lbsft"] * LBF * FT
    expected_nm = -NOZZLE_ARM_M * thrust_n * math.sin(delta_deg * DEG)
    if delta_deg == 0.0:
        assert abs(moment_nm) < 1e-9, f"straight nozzle should give no moment, got {moment_nm}"
    else:
        assert math.isclose(moment_nm, expected_nm, rel_tol=0.01), (
            f"TVC {delta_deg} deg: pitch moment {moment_nm:.4f} N m, expected "
            f"-l T sin(delta) = {expected_nm:.4f} N m")
        assert math.copysign(1.0, moment_nm) == -math.copysign(1.0, delta_deg), (
            "positive TVC angle must pitch the nose down (negative moment), like a positive "
            "elevator")


# --- limits ------------------------------------------------------------------------------------

@pytest.mark.parametrize("cmd_norm", [1.5, -1.5, 3.0, -3.0])
@pytest.mark.parametrize("surface", ["elevator", "tvc"])
def test_commands_beyond_unit_norm_saturate_at_20_deg(surface, cmd_norm):
    fdm = _fdm_at_paper_ic()
    fdm[f"fcs/{surface}-cmd-norm"] = cmd_norm
    _settle_actuators(fdm)
    pos = fdm[f"fcs/{surface}-pos-rad"]
    assert math.isclose(pos, math.copysign(20.0 * DEG, cmd_norm), rel_tol=1e-9), (
        f"{surface} command {cmd_norm} (norm) should saturate at "
        f"{math.copysign(20.0, cmd_norm)} deg, got {pos / DEG:.6f} deg")


def test_unit_norm_is_20_deg():
    fdm = _fdm_at_paper_ic()
    fdm["fcs/elevator-cmd-norm"] = 0.5
    fdm["fcs/tvc-cmd-norm"] = -0.25
    _settle_actuators(fdm)
    assert math.isclose(fdm["fcs/elevator-pos-rad"], 10.0 * DEG, rel_tol=1e-9), (
        "elevator command 0.5 (norm) should be 10 deg")
    assert math.isclose(fdm["fcs/tvc-pos-rad"], -5.0 * DEG, rel_tol=1e-9), (
        "TVC command -0.25 (norm) should be -5 deg")


# --- aircraft file and coefficient properties ---------------------------------------------------

def test_aircraft_file_has_no_output_section():
    root = ET.parse(XML).getroot()
    # FCS components use <output> for the property they drive; the data-logging section is a
    # top-level <output> element of <fdm_config>.
    assert root.find("output") is None, (
        f"{XML.name} must not have an <output> section (cost, clashes between instances)")


def test_every_paper_coefficient_is_a_property():
    fdm = _fdm_at_paper_ic()
    pm = fdm.get_property_manager()
    missing = [c for c in PAPER_FORM if not pm.hasNode(f"aero/coef/{c}")]
    assert not missing, f"coefficients of the paper's eqs. 5-6 missing under aero/coef/: {missing}"


def test_changing_cl0_at_run_time_changes_lift_on_next_step():
    # Two identical FDMs; change CL0 on one just before a step. Within that step the state that
    # feeds the aerodynamics is still identical, so lift differs by exactly dCL * qbar * S.
    a, b = _fdm_at_paper_ic(), _fdm_at_paper_ic()
    for _ in range(10):
        a.run()
        b.run()
    d_cl = 0.1
    b["aero/coef/CL0"] = b["aero/coef/CL0"] + d_cl
    a.run()
    b.run()
    assert a["aero/alpha-rad"] == b["aero/alpha-rad"], "alpha must not yet differ"
    qs_lbf = a["aero/qbar-area"]
    assert b["aero/qbar-area"] == qs_lbf, "dynamic pressure must not yet differ"
    d_lift = b["forces/fwz-aero-lbs"] - a["forces/fwz-aero-lbs"]
    assert math.isclose(d_lift, d_cl * qs_lbf, rel_tol=1e-6), (
        f"lift change {d_lift:.6f} lbf should be dCL*qS = {d_cl * qs_lbf:.6f} lbf")


# --- determinism -------------------------------------------------------------------------------

def _fly(ac: Aircraft, seconds: float) -> np.ndarray:
    rows = []
    for _ in range(round(seconds / DT_S)):
        ac.step()
        rows.append(np.concatenate([ac.read_state(), ac.read_extra()]))
    return np.array(rows)


def test_reset_is_bit_identical_and_equals_fresh_instance():
    trim = trim_point(NAME, 510.0, 46.0, -3.0)
    commands = np.zeros(len(sig.CMD))
    commands[sig.ELEVATOR] = trim.elevator_rad
    commands[sig.THROTTLE] = trim.throttle
    key = ("paper", 510.0)

    reused = Aircraft(NAME, DT_S)
    runs = []
    for _ in range(2):
        reused.reset(key, PAPER_IC, 0.0, 0.0, commands, seed=1)
        runs.append(_fly(reused, 5.0))
    fresh = Aircraft(NAME, DT_S)
    fresh.reset(key, PAPER_IC, 0.0, 0.0, commands, seed=1)
    runs.append(_fly(fresh, 5.0))

    assert runs[0].shape == (600, runs[0].shape[1]), "5 s at 120 Hz is 600 rows"
    assert np.array_equal(runs[0], runs[1]), "second reset at the same IC must fly bit-identically"
    assert np.array_equal(runs[0], runs[2]), "a reused Aircraft must fly like a fresh one"
    assert np.all(runs[0][:, sig.H] > 400.0), "the trimmed glide stays well above the ground"


# --- JSBSim's own program ----------------------------------------------------------------------

def test_standalone_script_flies_in_jsbsim_program():
    jsbsim = Path(sys.executable).parent / "jsbsim"
    if not jsbsim.is_file():
        pytest.skip(f"no jsbsim program next to {sys.executable} (it comes with pip's jsbsim)")
    run = subprocess.run(run_standalone.command(jsbsim), capture_output=True, text=True,
                         timeout=60, check=False)
    assert run.returncode == 0, f"jsbsim exited with {run.returncode}:\n{run.stderr[-2000:]}"
    events = run_standalone.parse_events(run.stdout)
    assert "trim commands" in events, "the trim-command event at t = 0 should have fired"
    start = events["trim commands"]
    assert math.isclose(start["gamma_deg"], -3.0, abs_tol=1e-3), (
        f"the IC file should give the paper's gamma -3 deg, got {start['gamma_deg']}")
    assert math.isclose(start["alpha_deg"], 8.2, abs_tol=1e-3), "IC alpha should be 8.2 deg"
    assert run_standalone.END_EVENT in events, (
        f"the run did not reach its end-of-run event; output tail:\n{run.stdout[-2000:]}")
    end = events[run_standalone.END_EVENT]
    assert end["time_s"] >= 19.99, f"the run ended at {end['time_s']} s, before 20 s"
    assert end["wow"] == 0 and end["h_agl_ft"] * FT > 100.0, (
        f"aircraft should still be airborne at the end, h_agl = {end['h_agl_ft'] * FT:.1f} m")
    step = events["TVC back to 0"]
    assert step["theta_deg"] < events["TVC step +5 deg"]["theta_deg"], (
        "a +5 deg TVC step should pitch the nose down")
