"""The speed brake in the aircraft file: its drag is qbar·S·CDsb·deployment in JSBSim's DRAG axis
(read back from JSBSim's own properties), its servo's rate limit, exactly zero drag when stowed,
and JSBSim's trim with the brake out (the extra thrust balances the extra drag).

Numbers and their sources: ``coland/aircraft/README.md`` (speed brake).
"""

from __future__ import annotations

import math

import pytest

from coland.harness.fdm import LBF, new_fdm, write_ic
from coland.harness.trim import trim_point

NAME = "aerosonde_tvc"
DT_S = 1.0 / 120.0
PAPER_IC = dict(altitude_m=510.0, ground_elevation_m=0.0, speed_mps=46.0, alpha_deg=8.2,
                theta_deg=5.2)
CDSB = 0.10  # the file's aero/coef/CDsb
SERVO_RATE_PER_S = 2.0 / 3.0  # full travel in 1.5 s


def _at_ic(brake: float):
    """An FDM at the paper's IC with the brake command at ``brake`` and every servo at its
    command (trim status passes actuators straight through)."""
    fdm = new_fdm(NAME, DT_S)
    write_ic(fdm, **PAPER_IC)
    fdm["fcs/speedbrake-cmd-norm"] = brake
    fdm.set_trim_status(True)
    fdm.run_ic()
    fdm.set_trim_status(False)
    return fdm


def test_coefficient_is_the_documented_one():
    assert _at_ic(0.0)["aero/coef/CDsb"] == pytest.approx(CDSB, abs=1e-12)


@pytest.mark.parametrize("brake", [0.3, 0.6, 1.0])
def test_drag_is_qbar_s_cdsb_times_deployment(brake):
    fdm = _at_ic(brake)
    assert fdm["fcs/speedbrake-pos-norm"] == pytest.approx(brake, abs=1e-12)
    expected = fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"] * fdm["aero/coef/CDsb"] * brake
    assert fdm["aero/force/speedbrake_drag_lbs"] == pytest.approx(expected, rel=1e-12)
    # ... and JSBSim adds it to the DRAG axis: the aerodynamic wind-axis force grows by it
    # (same IC, same α and qbar: the rest of the drag is the same)
    stowed = _at_ic(0.0)
    assert stowed["aero/qbar-psf"] == fdm["aero/qbar-psf"]
    extra = fdm["forces/fwx-aero-lbs"] - stowed["forces/fwx-aero-lbs"]
    assert abs(extra) == pytest.approx(expected, rel=1e-9)
    # the size the issue quotes: ΔCD 0.10 at the 510 m glide is about 68 N of drag
    if brake == 1.0:
        assert 60.0 < expected * LBF < 75.0


def test_stowed_brake_adds_exactly_zero():
    fdm = _at_ic(0.0)
    assert fdm["aero/force/speedbrake_drag_lbs"] == 0.0
    assert fdm["forces/fwx-aero-lbs"] == new_fdm_drag()


def new_fdm_drag() -> float:
    """The aerodynamic force at the paper's IC of an FDM whose brake command is never written."""
    fdm = new_fdm(NAME, DT_S)
    write_ic(fdm, **PAPER_IC)
    fdm.set_trim_status(True)
    fdm.run_ic()
    return fdm["forces/fwx-aero-lbs"]


def test_servo_moves_at_its_rate_limit():
    fdm = _at_ic(0.0)
    fdm["fcs/speedbrake-cmd-norm"] = 1.0
    pos = []
    for _ in range(round(2.0 / DT_S)):
        fdm.run()
        pos.append(fdm["fcs/speedbrake-pos-norm"])
    tick = SERVO_RATE_PER_S * DT_S
    # a pure rate limit: one rate step per tick until it reaches the command
    assert pos[0] == pytest.approx(tick, rel=1e-9)
    half = round(0.75 / DT_S) - 1  # after 0.75 s
    assert pos[half] == pytest.approx(0.5, abs=tick)
    full = math.ceil(1.5 / DT_S)
    assert pos[full - 2] < 1.0
    assert pos[full] == 1.0 and pos[-1] == 1.0
    # and back: retracts at the same rate, never below 0
    fdm["fcs/speedbrake-cmd-norm"] = -0.5
    for _ in range(round(2.0 / DT_S)):
        fdm.run()
    assert fdm["fcs/speedbrake-pos-norm"] == 0.0


def test_trim_with_the_brake_out_pays_its_drag_in_thrust():
    stowed = trim_point(NAME, 510.0, 46.0, -3.0)
    out = trim_point(NAME, 510.0, 46.0, -3.0, 0.0, 1.0)
    fdm = _at_ic(1.0)
    drag_n = fdm["aero/force/speedbrake_drag_lbs"] * LBF
    # thrust along the body axis balances the extra drag along the wind: ΔT cos α ≈ ΔD
    # (α moves by 0.2°, qbar is the same IC's; 2 % covers the lift's share of the change)
    d_thrust = out.thrust_n - stowed.thrust_n
    assert d_thrust * math.cos(math.radians(out.alpha_deg)) == pytest.approx(drag_n, rel=0.02)
    assert 0.0 < out.throttle < 1.0 and out.throttle > 5 * stowed.throttle
    assert abs(out.elevator_deg - stowed.elevator_deg) < 0.5  # no pitching moment of its own
    # a stowed brake asks for the very same trim (bit for bit)
    assert trim_point(NAME, 510.0, 46.0, -3.0, 0.0, 0.0) == stowed
