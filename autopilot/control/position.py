"""Horizontal position loop, eqs (24) to (26): position and velocity errors to phi_d, theta_d.

As implemented (ENU, ``p`` in x, y; setpoint feed-forward ``v_ff``, ``a_ff`` added):

    v_d  = K_p (p_d - p) + v_ff            (26, plus velocity feed-forward)
    a_p  = K_v (v_d - p_dot) + a_ff        (25, plus acceleration feed-forward)
    phi_d   = cos(theta) cos(phi) / g (sin(psi) a_x - cos(psi) a_y)        (24)
    theta_d = cos(theta) cos(phi) / g (cos(psi) a_x + sin(psi) a_y)        (24)

both clipped to ``+/- POS_TILT_MAX``. ``a_p`` (the paper's ``x_p dot``) is a desired horizontal
acceleration; the feed-forward terms make a trajectory with known derivatives (eqs 27 to 29)
followed without a steady lag, and vanish for way-points. With the force observer on
(``FOBS_ENABLE``, issue 23) its estimate of eq. (1)'s ``d_x / m``, ``d_y / m`` is subtracted from
``a_p`` before eq. (24).

Sign check of eq. (24) against eq. (1) in ENU. With the altitude law holding
``U_z cos(phi) cos(theta) = m g`` and yaw psi, eq. (1) gives, in the heading frame,
``a_forward = cos(psi) a_x + sin(psi) a_y = g tan(theta)`` and
``a_left = -sin(psi) a_x + cos(psi) a_y = -g tan(phi) / cos(theta)``. So a positive x error at
psi = 0 gives ``a_x > 0``, ``theta_d > 0``, and eq. (1)'s ``x_ddot = sin(theta) cos(phi) U_z / m``
is positive: the vehicle pitches nose-down towards +x (body FLU, positive pitch tilts the thrust
forward). A positive y error gives ``phi_d < 0`` and ``y_ddot = -cos(psi) sin(phi) U_z / m > 0``.
Eq. (24)'s signs are right; its ``cos(theta) cos(phi) / g`` is the small-angle inverse of the
tangents, evaluated at the measured attitude (``tests/test_position.py`` checks both signs).
"""
from __future__ import annotations

import math

from ..parameters import ParameterTable, ParamSpec, spec_from_config

__all__ = ["PositionController", "param_specs"]

_GAINS = (
    ("POS_KP_X", "kp_x", "position gain K_x, eq. 26, 1/s"),
    ("POS_KP_Y", "kp_y", "position gain K_y, eq. 26, 1/s"),
    ("POS_KV_X", "kv_x", "velocity gain K_vx, eq. 25, 1/s"),
    ("POS_KV_Y", "kv_y", "velocity gain K_vy, eq. 25, 1/s"),
)


def param_specs(section: dict) -> list[ParamSpec]:
    """Position-loop parameters from the ``position`` YAML (gains, tilt limit, command filter)."""
    path = section.get("__file__", "<controller config>")
    gains = section.get("gains", {})
    specs = [spec_from_config(gains, key, path, "position.gains", name=name, min=0.0, max=20.0,
                              description=text, source="section 3.1")
             for name, key, text in _GAINS]
    specs.append(spec_from_config(
        section, "tilt_max_rad", path, "position", name="POS_TILT_MAX", min=0.05, max=1.2,
        description="limit on phi_d and theta_d from the position loop, rad", source="design"))
    cf = section.get("command_filter", {})
    specs.append(spec_from_config(
        cf, "wn_rad_s", path, "position.command_filter", name="POS_CF_WN", min=1.0, max=300.0,
        description="natural frequency of the filter differentiating phi_d, theta_d, rad/s",
        source="design"))
    specs.append(spec_from_config(
        cf, "zeta", path, "position.command_filter", name="POS_CF_ZETA", min=0.3, max=3.0,
        description="damping of the filter differentiating phi_d, theta_d", source="design"))
    return specs


class PositionController:
    """Eqs (24) to (26) with velocity and acceleration feed-forward.

    Parameters
    ----------
    params : ParameterTable
        Holds the ``POS_*`` parameters of :func:`param_specs`.
    g : float
        Gravity, m/s^2 (Table A1).
    """

    PARAMS = ("POS_KP_X", "POS_KP_Y", "POS_KV_X", "POS_KV_Y", "POS_TILT_MAX")

    def __init__(self, params: ParameterTable, g: float):
        self._g = g
        self.configure(params)

    def configure(self, params: ParameterTable) -> None:
        """Read the gains (again, after a parameter change)."""
        self._kp_x, self._kp_y, self._kv_x, self._kv_y, self._tilt = (
            params.get(name) for name in self.PARAMS)

    def attitude(self, pos, vel, pos_d, vel_ff, acc_ff, cos_tilt: float,
                 psi: float, dist_acc=None) -> tuple[float, float]:
        """Desired roll and pitch (rad) for a horizontal position setpoint.

        Parameters
        ----------
        pos, vel : sequence of floats
            Measured position (m) and velocity (m/s), ENU; only x and y are used.
        pos_d, vel_ff, acc_ff : sequence of floats
            Setpoint position (m), velocity (m/s) and acceleration (m/s^2), ENU.
        cos_tilt : float
            cos(phi) cos(theta) of the measured attitude.
        psi : float
            Measured yaw, rad.
        dist_acc : pair of floats, optional
            The force observer's estimate of eq. (1)'s ``d_x, d_y`` over ``m`` (m/s^2, ENU;
            ``autopilot/observers/force_observer.py``), subtracted from ``x_p dot``, ``y_p dot``
            of eq. (25): the compensation of issue 23. Omitted: the paper's law, unchanged.
        """
        vdx = self._kp_x * (pos_d[0] - pos[0]) + vel_ff[0]
        vdy = self._kp_y * (pos_d[1] - pos[1]) + vel_ff[1]
        ax = self._kv_x * (vdx - vel[0]) + acc_ff[0]
        ay = self._kv_y * (vdy - vel[1]) + acc_ff[1]
        if dist_acc is not None:
            ax -= dist_acc[0]
            ay -= dist_acc[1]
        s, c = math.sin(psi), math.cos(psi)
        k = cos_tilt / self._g
        lim = self._tilt
        phi_d = k * (s * ax - c * ay)
        theta_d = k * (c * ax + s * ay)
        phi_d = -lim if phi_d < -lim else lim if phi_d > lim else phi_d
        theta_d = -lim if theta_d < -lim else lim if theta_d > lim else theta_d
        return phi_d, theta_d
