"""The layouts of the named DEBUG_FLOAT_ARRAY messages: the simulator's TRUTH, the autopilot's
DIST_EST (``docs/contracts.md``). The one home of these indices for the simulator that writes
TRUTH, the autopilot that writes DIST_EST and relays TRUTH, and the ground station that reads both.
"""
from __future__ import annotations

__all__ = ["TRUTH_NAME", "TRUTH_ARRAY_ID", "TRUTH_DIST", "TRUTH_DIST_Z", "TRUTH_OMEGA",
           "TRUTH_POS_ENU", "TRUTH_VEL_ENU", "TRUTH_EULER", "TRUTH_RATES",
           "TRUTH_SCENARIO_TIME", "TRUTH_LENGTH", "DIST_EST_NAME", "DIST_EST_ARRAY_ID",
           "DIST_EST", "DIST_EST_FORCE", "truth_array"]

# TRUTH, array_id 1, time_usec = simulation time; paper frames, SI units.
TRUTH_NAME = "TRUTH"
TRUTH_ARRAY_ID = 1
TRUTH_DIST = slice(0, 3)        # d_phi, d_theta, d_psi: matched disturbance torques, N m
TRUTH_DIST_Z = 3                # d_z: vertical disturbance, N
TRUTH_OMEGA = slice(4, 8)       # rotor speeds 1..4 after the rotor lag (eq. 7), rad/s
TRUTH_POS_ENU = slice(8, 11)    # x East, y North, z Up, m
TRUTH_VEL_ENU = slice(11, 14)   # m/s
TRUTH_EULER = slice(14, 17)     # phi, theta, psi: ZYX Euler of the FLU body in ENU, rad
TRUTH_RATES = slice(17, 20)     # p, q, r in FLU, rad/s
TRUTH_SCENARIO_TIME = 20        # s since arming, -1 before
TRUTH_LENGTH = 21               # the rest of the 58 floats are zero

# DIST_EST, array_id 2, time_usec = simulation time.
DIST_EST_NAME = "DIST_EST"
DIST_EST_ARRAY_ID = 2
DIST_EST = slice(0, 3)          # d_phi_hat, d_theta_hat, d_psi_hat, N m
DIST_EST_FORCE = slice(3, 5)    # d_x_hat, d_y_hat of eq. (1), East and North, N: the force
                                # observer's (FOBS_ENABLE, issue 23), 0 while it is off


def truth_array(s, dist, scenario_time_s: float) -> list[float]:
    """The TRUTH payload of the plant state ``s`` (simulator/dynamics.py's 16 states: x, y, z,
    vx, vy, vz, phi, theta, psi, p, q, r, omega_1..4) and the disturbance (d_phi, d_theta, d_psi,
    d_z), in the order above.

    >>> a = truth_array(list(range(16)), (0.1, 0.2, 0.3, 0.4), 2.5)
    >>> a[TRUTH_OMEGA], a[TRUTH_POS_ENU], a[TRUTH_SCENARIO_TIME], len(a) == TRUTH_LENGTH
    ([12, 13, 14, 15], [0, 1, 2], 2.5, True)
    """
    return [dist[0], dist[1], dist[2], dist[3], s[12], s[13], s[14], s[15],
            s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11],
            scenario_time_s]
