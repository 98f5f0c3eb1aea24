"""Payloads: the vehicle's mass and the position of its centre of mass as functions of scenario
time, from a scenario's checked ``payload`` (``dobc_sitl_shared.config.check_payload``).

Simulator only: the autopilot's model keeps Table A1's mass and a centre of mass at the rotors'
centre, so a payload is a model error, and an offset centre of mass a matched disturbance.

- ``pick_up``: ``mass_kg`` more from ``start_s`` (to ``end_s`` when given, then released);
- ``drop``: ``mass_kg`` carried from arming (scenario time 0) and released at ``start_s``;
- ``com_offset``: from ``start_s`` the centre of mass lies ``offset_m = (x_c, y_c)`` (m, body FLU,
  in the rotors' plane) from the rotors' centre; several offsets add.

A payload is a point mass at the centre of mass: the inertia about it stays Table A1's (5 g
carried 8 mm off-centre would add m d^2 = 3.2e-7 kg m^2, 2 % of I_x = 16.6e-6 kg m^2;
``model_error`` scales the inertias where that matters). Its effect on the plant
is in ``simulator/faults.py`` (the mass in eq. 1, the offset as the torque of the thrust about the
new centre of mass in eq. 2).
"""
from __future__ import annotations

__all__ = ["Payload"]


class Payload:
    """The mass (kg) and the centre-of-mass offset (m, body FLU) at scenario time ``t``.

    Parameters
    ----------
    items : sequence of dict
        A scenario's checked ``payload``.
    mass_kg : float
        The vehicle's own mass (Table A1's m, or the model error's).

    Examples
    --------
    >>> p = Payload([{"kind": "drop", "mass_kg": 0.005, "start_s": 10.0},
    ...              {"kind": "com_offset", "offset_m": (0.004, 0.0), "start_s": 2.0}], 0.028)
    >>> p.mass(5.0), p.mass(10.0), p.offset(1.0), p.offset(2.0)
    (0.033, 0.028, (0.0, 0.0), (0.004, 0.0))
    """

    def __init__(self, items, mass_kg: float):
        self.m0 = float(mass_kg)
        # (start, end or None, mass): the intervals in which a mass is carried.
        self._masses = [(0.0, item["start_s"], item["mass_kg"]) if item["kind"] == "drop"
                        else (item["start_s"], item.get("end_s"), item["mass_kg"])
                        for item in items if item["kind"] in ("drop", "pick_up")]
        self._offsets = [(item["start_s"], item["offset_m"]) for item in items
                         if item["kind"] == "com_offset"]

    def mass(self, t: float) -> float:
        """The vehicle's mass at scenario time ``t``, kg: exactly ``mass_kg`` with nothing
        carried."""
        m = self.m0
        for start, end, mass in self._masses:
            if t >= start and (end is None or t < end):
                m += mass
        return m

    def offset(self, t: float) -> tuple[float, float]:
        """The centre of mass's offset from the rotors' centre at ``t``, (x_c, y_c) m, body FLU."""
        x = y = 0.0
        for start, (dx, dy) in self._offsets:
            if t >= start:
                x += dx
                y += dy
        return x, y
