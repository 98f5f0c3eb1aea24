"""The plant's own eq. (5), read back through its dynamics: the wrench the rotors produce.

The simulator computes eq. (5) inside ``simulator/dynamics.py``'s ``Derivative``; this evaluates
that derivative for a vehicle at rest and level (no rates, so no gyroscopic or Coriolis terms, and
no disturbance) with the given rotor speeds, and recovers the wrench from eqs (1) and (2):
U_z = m a_z + m g, U_phi = I_x p', U_theta = I_y q', U_psi = I_z r'.
"""
import math

from simulator.dynamics import Derivative


def wrench(vehicle, omega_sq):
    """(U_z N, U_phi, U_theta, U_psi N m) of squared rotor speeds ``omega_sq`` (rad^2/s^2)."""
    state = [0.0] * 12 + [math.sqrt(w) for w in omega_sq]
    d = Derivative(vehicle)(state, [0.0] * 4, (0.0, 0.0, 0.0, 0.0))
    return (vehicle.m * d[5] + vehicle.m * vehicle.g, vehicle.ix * d[9], vehicle.iy * d[10],
            vehicle.iz * d[11])
