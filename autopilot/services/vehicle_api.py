"""The vehicle as the ground-station services see it: a small interface the daemon implements.

The services (``autopilot/services``) read the vehicle's state and ask it to act; they never
reach into the flight controller or the navigator. Everything here is in MAVLink's frames and
units, already converted (``dobc_sitl_shared/frames.py`` is where the vehicle converts): world NED
(x North, y East, z Down) about home, body FRD (x forward, y right, z down), radians, metres,
seconds. The only exception is the disturbance estimate, which stays in the paper's axes as the
``DIST_EST`` array of ``docs/contracts.md`` documents.

Every action returns ``(ok, reason)``: ``reason`` is a short human-readable sentence (at most a
STATUSTEXT, 50 characters, ideally) saying why the vehicle refused, and ``""`` when it accepted.
Actions must not raise on bad requests; the services validate what the wire can get wrong
(ranges, NaN, unknown numbers) before calling.

Time: ``time_usec`` fields are simulation time in microseconds since the simulator started (the
clock of the HIL link); ``time_boot_ms`` arguments are the same clock in milliseconds.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple, Protocol, Sequence

from dobc_sitl_shared.px4_modes import AutoSubMode, MainMode

if TYPE_CHECKING:
    from autopilot.navigation.mission import MissionItem

__all__ = [
    "MainMode",       # re-exported from dobc_sitl_shared.px4_modes, their home
    "AutoSubMode",
    "StateSnapshot",
    "TargetSnapshot",
    "Vehicle",
]

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class StateSnapshot(NamedTuple):
    """The vehicle's estimated state at one control step, in MAVLink frames.

    Attributes
    ----------
    time_usec : int
        Simulation time of the state, us.
    pos_ned_m : tuple of 3 float
        Position about home (the local origin), NED, m.
    vel_ned_m_s : tuple of 3 float
        Velocity, NED, m/s.
    q_ned_frd : tuple of 4 float
        Attitude quaternion ``(w, x, y, z)`` of the FRD body in NED.
    euler_ned_frd_rad : tuple of 3 float
        The same attitude as ZYX Euler ``(roll, pitch, yaw)``, rad.
    rates_frd_rad_s : tuple of 3 float
        Body rates ``(p, q, r)`` about FRD axes, rad/s.
    lat_deg, lon_deg : float
        Geodetic position, degrees (WGS-84).
    alt_m : float
        Altitude, m, in the reference of :attr:`Vehicle.home` (AMSL).
    """

    time_usec: int
    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    q_ned_frd: Quat
    euler_ned_frd_rad: Vec3
    rates_frd_rad_s: Vec3
    lat_deg: float
    lon_deg: float
    alt_m: float


class TargetSnapshot(NamedTuple):
    """The reference the controller used at one step, in MAVLink frames.

    Components the current mode does not use are NaN (for example the position target while
    attitude setpoints are flown).

    Attributes
    ----------
    time_usec : int
        Simulation time of the step, us.
    pos_ned_m, vel_ned_m_s, acc_ned_m_s2 : tuple of 3 float
        Position (about home), velocity and acceleration references, NED, SI units.
    yaw_rad, yaw_rate_rad_s : float
        Heading reference (NED, 0 = North, positive clockwise seen from above), rad, and its rate,
        rad/s.
    q_ned_frd : tuple of 4 float
        Attitude reference ``(w, x, y, z)`` of the FRD body in NED (from the position loop's
        roll/pitch and the yaw reference).
    rates_frd_rad_s : tuple of 3 float
        Body-rate reference, FRD, rad/s.
    thrust : float
        Collective thrust reference normalised to ``[0, 1]`` (``U_z / u1_max``).
    """

    time_usec: int
    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    acc_ned_m_s2: Vec3
    yaw_rad: float
    yaw_rate_rad_s: float
    q_ned_frd: Quat
    rates_frd_rad_s: Vec3
    thrust: float


class Vehicle(Protocol):
    """What the ground-station services need from the vehicle.

    Attributes are read often (every telemetry message): plain attributes or cheap properties.
    """

    armed: bool
    """True while the motors are armed."""

    main_mode: int
    """Current PX4 main mode (:class:`MainMode`)."""

    sub_mode: int
    """Current PX4 sub mode (:class:`AutoSubMode` in AUTO, else 0)."""

    landed_state: int
    """``MAV_LANDED_STATE_*``: 1 on ground, 2 in air, 3 taking off, 4 landing (0 unknown)."""

    has_hil_data: bool
    """True while HIL states arrive from the simulator (fresh within the vehicle's timeout)."""

    prearm_ok: bool
    """True when :meth:`arm` without force would be accepted now (pre-arm checks pass)."""

    home: tuple[float, float, float] | None
    """Home ``(lat_deg, lon_deg, alt_m AMSL)``: the origin of every local NED/ENU position.

    ``None`` until the first HIL state; afterwards it does not change, so local positions and
    mission items converted once stay valid.
    """

    home_position: tuple[float, float, float, float, float, float] | None
    """Where a return goes, as HOME_POSITION reports it: ``(lat_deg, lon_deg, alt_m AMSL,
    north_m, east_m, down_m)``, the last three about :attr:`home`. At :attr:`home` until a
    mission's DO_SET_HOME moves it; ``None`` until the first HIL state.
    """

    def state(self) -> StateSnapshot | None:
        """The latest estimated state, or ``None`` before the first HIL state."""

    def targets(self) -> TargetSnapshot | None:
        """The reference of the latest control step, or ``None`` before the first step."""

    def dist_estimate(self) -> Vec3:
        """Disturbance estimate ``(d_phi, d_theta, d_psi)``, N m, paper's axes (0: no observer)."""

    def force_estimate(self) -> tuple[float, float]:
        """The force observer's ``(d_x, d_y)`` of eq. (1), N, East and North (0 while off)."""

    def rotor_speed_cmd(self) -> tuple[float, float, float, float]:
        """Commanded rotor speeds 1..4 (paper's numbering), rad/s; zeros while disarmed."""

    def arm(self, force: bool) -> tuple[bool, str]:
        """Arm. ``force`` skips the pre-arm checks (MAV_CMD_COMPONENT_ARM_DISARM p2 = 21196)."""

    def disarm(self, force: bool) -> tuple[bool, str]:
        """Disarm. Without ``force`` the vehicle may refuse in the air; with it, it must not."""

    def set_mode(self, main: int, sub: int) -> tuple[bool, str]:
        """Switch to PX4 mode ``(main, sub)``, a known mode (the caller checked the numbers)."""

    def takeoff(self, alt_m: float | None) -> tuple[bool, str]:
        """Take off to ``alt_m`` above home, m (``None``: the vehicle's default altitude)."""

    def land(self) -> tuple[bool, str]:
        """Land at the current horizontal position."""

    def return_to_launch(self) -> tuple[bool, str]:
        """Return to home and land."""

    def set_mission(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        """Replace the mission (an empty sequence clears it). Refusing keeps the old one.

        Items are validated and converted to local ENU about :attr:`home`
        (:mod:`autopilot.navigation.mission`); ``items[k].seq == k``. Once accepted, item 0 is
        current. Progress is reported back through the mission service's ``on_current``,
        ``on_reached`` and ``on_complete`` (``Router.mission``).
        """

    def start_mission(self, first_seq: int) -> tuple[bool, str]:
        """Fly the mission from item ``first_seq`` (AUTO.MISSION); ``0 <= first_seq < n``."""

    def set_current_mission_item(self, seq: int) -> tuple[bool, str]:
        """Make ``seq`` the current item (fly there next if the mission is running)."""

    def position_target(self, time_boot_ms: int, type_mask: int, pos_ned_m: Vec3,
                        vel_ned_m_s: Vec3, acc_ned_m_s2: Vec3, yaw_rad: float,
                        yaw_rate_rad_s: float) -> tuple[bool, str]:
        """An offboard position/velocity/acceleration setpoint, already in LOCAL_NED about home.

        Parameters
        ----------
        time_boot_ms : int
            Simulation time the setpoint is meant for, ms (0: now). The GCS runs on wall time and
            reads our clock from SYSTEM_TIME/ATTITUDE timestamps; when the simulation runs faster
            than real time the setpoint may be older than the current step, and the vehicle can
            extrapolate it with its velocity and acceleration feed-forward terms. A stamp ahead
            of the current step (by at most 1 s) is held until its time; one further away than
            1 s either way is on another clock and taken as "now".
        type_mask : int
            ``POSITION_TARGET_TYPEMASK`` bits: a set bit means "ignore". Consistent with the values:
            every ignored component is NaN, every other one is finite.
        pos_ned_m, vel_ned_m_s, acc_ned_m_s2 : tuple of 3 float
            Position (about home), velocity and acceleration feed-forward, NED, SI units.
        yaw_rad, yaw_rate_rad_s : float
            Heading (NED, absolute), rad, and yaw rate, rad/s; NaN when ignored (both NaN: hold
            the current heading).
        """

    def attitude_target(self, time_boot_ms: int, type_mask: int, q_ned_frd: Quat | None,
                        rates_frd_rad_s: Vec3, thrust: float) -> tuple[bool, str]:
        """An offboard attitude setpoint.

        Parameters
        ----------
        time_boot_ms : int
            Simulation time the setpoint is meant for, ms (0: now); see :meth:`position_target`.
        type_mask : int
            ``ATTITUDE_TARGET_TYPEMASK`` bits as received (set = ignore).
        q_ned_frd : tuple of 4 float or None
            Unit attitude quaternion ``(w, x, y, z)`` of FRD in NED; ``None`` when ignored.
        rates_frd_rad_s : tuple of 3 float
            Body-rate feed-forward, FRD, rad/s; NaN where ignored.
        thrust : float
            Collective thrust in ``[0, 1]``; NaN when ignored (THROTTLE_IGNORE), which means hold
            the current altitude with the position loop's thrust.
        """
