"""Signal layouts shared by the controllers and the harness (controllers never import harness).

Everything is batched over agents: a state matrix ``X`` has one row per agent and the columns of
:data:`STATE`; a reference matrix ``R`` the columns of :data:`REF`; a command matrix ``U`` the
columns of :data:`CMD`. SI units, angles in rad, deflections absolute (trim included).
Sign conventions: elevator and TVC positive = nose-down moment; aileron positive = roll right;
throttle 0..1; speed brake 0..1 (0 stowed, 1 fully out; the last column, written by the energy
manager :mod:`coland.controllers.energy`, else held at its trim value 0). The reference also
carries the equilibrium at the agent's current height (trim elevator and trim α from the trim
schedule): the paper's control signals are *changes* around it.
"""

from __future__ import annotations

STATE = (
    "x_m", "y_m", "h_m", "speed_mps", "alpha_rad", "gamma_rad", "theta_rad", "phi_rad",
    "psi_rad", "p_radps", "q_radps", "r_radps", "hdot_mps",
)
X_, Y_, H, V, ALPHA, GAMMA, THETA, PHI, PSI, P, Q, R_, HDOT = range(len(STATE))

REF = ("h_ref_m", "hdot_ref_mps", "gamma_ref_rad", "speed_ref_mps", "y_ref_m", "psi_ref_rad",
       "elevator_trim_rad", "alpha_trim_rad", "h_cons_m")
(H_REF, HDOT_REF, GAMMA_REF, SPEED_REF, Y_REF, PSI_REF, ELEV_TRIM, ALPHA_TRIM,
 H_CONS) = range(len(REF))

CMD = ("elevator_rad", "tvc_rad", "throttle", "aileron_rad", "rudder_rad", "speedbrake")
ELEVATOR, TVC, THROTTLE, AILERON, RUDDER, SPEEDBRAKE = range(len(CMD))
