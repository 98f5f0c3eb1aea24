"""A deterministic in-memory :class:`autopilot.services.vehicle_api.Vehicle` for protocol unit tests.

It flies nothing: it records every call in ``calls`` and answers from plain attributes that a
test sets (``refuse`` maps a method name to the reason it should refuse with; ``snapshot`` and
``target`` are what ``state()`` and ``targets()`` return, ``None`` allowed). End-to-end tests use
the real daemon instead.
"""
from __future__ import annotations

import math

from autopilot.services.vehicle_api import MainMode, StateSnapshot, TargetSnapshot

HOME = (47.397742, 8.545594, 488.0)


class FakeVehicle:
    def __init__(self, *, has_hil_data: bool = True, home=HOME):
        self.armed = False
        self.main_mode = int(MainMode.POSCTL)
        self.sub_mode = 0
        self.landed_state = 1
        self.has_hil_data = has_hil_data
        self.prearm_ok = has_hil_data
        self.home = home
        self.mission = ()
        self.calls: list[tuple] = []
        self.refuse: dict[str, str] = {}
        self.time_usec = 1_000_000
        self.snapshot = StateSnapshot(
            time_usec=self.time_usec, pos_ned_m=(1.0, 2.0, -3.0), vel_ned_m_s=(0.1, 0.2, -0.3),
            q_ned_frd=(1.0, 0.0, 0.0, 0.0), euler_ned_frd_rad=(0.01, -0.02, 1.5),
            rates_frd_rad_s=(0.001, 0.002, 0.003), lat_deg=HOME[0] + 1e-5, lon_deg=HOME[1] + 2e-5,
            alt_m=HOME[2] + 3.0)
        self.target = TargetSnapshot(
            time_usec=self.time_usec, pos_ned_m=(1.0, 2.0, -3.0), vel_ned_m_s=(0.0, 0.0, 0.0),
            acc_ned_m_s2=(0.0, 0.0, 0.0), yaw_rad=1.5, yaw_rate_rad_s=0.0,
            q_ned_frd=(1.0, 0.0, 0.0, 0.0), rates_frd_rad_s=(math.nan, math.nan, math.nan),
            thrust=0.5)

    @property
    def home_position(self):
        return None if self.home is None else (*self.home, 0.0, 0.0, 0.0)

    # -- snapshots --------------------------------------------------------------------------------
    def state(self):
        return self.snapshot

    def targets(self):
        return self.target

    def dist_estimate(self):
        return (0.001, -0.002, 0.0005)

    def force_estimate(self):
        return (0.0125, -0.003)

    def rotor_speed_cmd(self):
        return (2000.0, 2100.0, 2200.0, 2300.0)

    # -- actions --------------------------------------------------------------------------------
    def _act(self, name, *args):
        self.calls.append((name, *args))
        reason = self.refuse.get(name)
        return (False, reason) if reason else (True, "")

    def arm(self, force):
        if not force and not self.prearm_ok:
            self.calls.append(("arm", force))
            return False, "no HIL data from the simulator"
        ok, reason = self._act("arm", force)
        self.armed = self.armed or ok
        return ok, reason

    def disarm(self, force):
        ok, reason = self._act("disarm", force)
        self.armed = self.armed and not ok
        return ok, reason

    def set_mode(self, main, sub):
        ok, reason = self._act("set_mode", main, sub)
        if ok:
            self.main_mode, self.sub_mode = main, sub
        return ok, reason

    def takeoff(self, alt_m):
        return self._act("takeoff", alt_m)

    def land(self):
        return self._act("land")

    def return_to_launch(self):
        return self._act("return_to_launch")

    def set_mission(self, items):
        ok, reason = self._act("set_mission", tuple(items))
        if ok:
            self.mission = tuple(items)
        return ok, reason

    def start_mission(self, first_seq):
        return self._act("start_mission", first_seq)

    def set_current_mission_item(self, seq):
        return self._act("set_current_mission_item", seq)

    def position_target(self, time_boot_ms, type_mask, pos_ned_m, vel_ned_m_s, acc_ned_m_s2,
                        yaw_rad, yaw_rate_rad_s):
        return self._act("position_target", time_boot_ms, type_mask, pos_ned_m, vel_ned_m_s,
                         acc_ned_m_s2, yaw_rad, yaw_rate_rad_s)

    def attitude_target(self, time_boot_ms, type_mask, q_ned_frd, rates_frd_rad_s, thrust):
        return self._act("attitude_target", time_boot_ms, type_mask, q_ned_frd, rates_frd_rad_s,
                         thrust)
