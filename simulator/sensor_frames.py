"""The imu sensing rung's frames of one step: what the autopilot's sensors would tell it.

On this rung the simulator speaks PX4's sensor-level simulator interface (``docs/protocol.md``,
"HIL link, imu rung"). Each 1 ms step is a batch of messages, sent back to back in one UDP
datagram (one wake-up of the autopilot a step, as on the paper rung, instead of three), in this
order:

1. ODOMETRY, on the steps where a motion-capture sample arrives (``simulator/mocap.py``), or
   with the Flow deck as the position source (``sensors.position_source: flow``) instead
   HIL_OPTICAL_FLOW and DISTANCE_SENSOR on the steps where theirs arrive
   (``simulator/flow_deck.py``),
2. HIL_STATE_QUATERNION, the exact state: ground truth only, as in PX4 SITL, on the steps
   of the truth's grid (50 Hz) and on every step until the autopilot has answered
   (``simulator/bridge.py``),
3. HIL_SENSOR last, the lockstep trigger: accelerometer and gyroscope every step
   (``simulator/imu.py``), magnetometer and barometer when they have a new sample.

The accelerometer measures the specific force, the non-gravitational force per unit mass, in
body FRD: the plant's own acceleration plus gravity's, R^T (dv/dt + g up), from the plant's
derivative at the step's state. Whatever forces the plant integrates, the accelerometer feels:
with the paper's eqs (1) to (7) that is the rotor thrust along body z and the vertical
disturbance force d_z, (0, 0, -T/m) + R^T (0, 0, -d_z/m). Resting on the ground, where the ground
carries what the rotors do not, it is (0, 0, -g). The sensors sit at the centre of mass.

A touchdown is felt too. The plant's ground stops a vehicle that meets it within one step (and
levels it), a contact force the derivative does not contain; so at the next step the sensors' true
inputs carry what the ground took away over that step (``Plant.contact_impulse``): the
accelerometer the velocity removed over the step, R^T (-v / dt), the gyroscope the roll and pitch
removed, (-phi, -theta) / dt about body x and y (to first order in the tilt). Without it the
estimator saw a vehicle still descending at the touchdown speed, through the ground, until the
motion capture pulled it back.
"""
from __future__ import annotations

import functools
import math
from array import array

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import SensorParams
from dobc_sitl_shared.hil_codec import FastFrame

from . import native
from .aerodynamics import AeroDerivative
from .barometer import Barometer
from .dynamics import Derivative
from .flow_deck import FlowDeck, body_motion
from .imu import InertialSensor
from .magnetometer import Magnetometer
from .mocap import Mocap
from .sensor_noise import stream

__all__ = ["ImuRung", "FIELDS_ACCEL", "FIELDS_GYRO", "FIELDS_MAG", "FIELDS_BARO"]

# HIL_SENSOR.fields_updated groups, as PX4's simulator interface checks them.
FIELDS_ACCEL = 0b111                    # xacc, yacc, zacc
FIELDS_GYRO = 0b111000                  # xgyro, ygyro, zgyro
FIELDS_MAG = 0b111000000                # xmag, ymag, zmag
FIELDS_BARO = 512 | 2048 | 4096         # abs_pressure, pressure_alt, temperature
_NAN = math.nan
# ODOMETRY's upper-right triangle of the 6x6 pose covariance (x, y, z, roll, pitch, yaw), row
# by row: the diagonal's places in the 21 floats.
_DIAGONAL = (0, 6, 11, 15, 18, 20)


class ImuRung:
    """The sensors of one run and the frames they make, step by step.

    Parameters
    ----------
    derivative : callable
        The plant's own ``(state, rotor command, inputs) -> d(state)/dt`` (the function its
        RK4 integrates, ``simulator/dynamics.py``): its acceleration gives the specific force.
    g : float
        The plant's gravity, m/s^2.
    sensors : SensorParams
        From ``dobc_sitl_shared.config.load_sensors``.
    seed : int
        The run's seed; each sensor draws from its own stream of it (``sensor_noise.stream``).
    dt : float
        The plant's step, s.
    home_alt_m : float
        Altitude of the local frame's origin above mean sea level, m (the barometer's).
    sysid, compid : int
        The simulator's MAVLink identity.
    compiled : bool or None
        Compute the attitude, the specific force and the accelerometer's and gyroscope's samples
        with the C twin (``simulator/_native.c`` ``inertial_fields``: bit for bit
        :meth:`_inertial` with ``InertialSensor.sample``, about ten times faster), and a plain
        step's whole batch in one call (``imu_batch``: :meth:`_plain_batch`). None (the
        default): where it is built and current (``native.TWIN``) and ``derivative`` is the
        plant's own ``Derivative`` or ``AeroDerivative`` (a bound ``__call__``, as the plant
        keeps it), whose arithmetic the twin has; any other derivative runs in Python. True
        requires both; False: Python.
    batched : bool
        :meth:`frames` gives the step's batch as one datagram (its frames back to back, the
        default) or, False, as a tuple of one-message datagrams, the way a simulator written
        for PX4 sends them (``simulator --message-per-datagram``, for the autopilot's tests).
    """

    def __init__(self, derivative, g: float, sensors: SensorParams, seed: int, dt: float,
                 home_alt_m: float, sysid: int, compid: int, compiled: bool | None = None,
                 batched: bool = True):
        self.gyro = InertialSensor(sensors.gyro, stream(seed, "gyro"), dt)
        self.accel = InertialSensor(sensors.accel, stream(seed, "accel"), dt)
        self.barometer = Barometer(sensors.barometer, stream(seed, "barometer"), dt, home_alt_m)
        self.magnetometer = Magnetometer(sensors.magnetometer, stream(seed, "magnetometer"), dt)
        self.position_source = sensors.position_source
        if self.position_source == "flow":
            self.mocap = None
            self.flow_deck = FlowDeck(sensors.flow, sensors.tof, stream(seed, "flow"),
                                      stream(seed, "tof"), dt, sysid, compid)
        else:
            self.mocap = Mocap(sensors.mocap, stream(seed, "mocap"), dt)
            self.flow_deck = None
        self.mocap_rate_hz = sensors.mocap.rate_hz
        self._derivative, self._g = derivative, g
        self._dt = dt
        self.batched = batched
        self._twin = None
        owner = getattr(derivative, "__self__", None)
        known = type(owner) in (Derivative, AeroDerivative)
        if compiled and not known:
            raise ValueError("the imu rung's C twin has only the plant's Derivative and "
                             f"AeroDerivative, not {derivative!r}: pass compiled=None or False")
        if known and native.TWIN.choose(compiled):
            constants = native.rk4_constants(owner.v) + (
                owner.aero_constants if type(owner) is AeroDerivative else ())
            self._twin = native.module.inertial_fields
            self._twin_terms = (constants, (g, frames._HALF_PI, frames._TWO_PI, math.pi),
                                self.accel.twin_terms(), self.gyro.twin_terms())
        self._ids = (sysid, compid)
        self._hil_sensor = FastFrame(mavlink.MAVLink_hil_sensor_message)
        # The batch of a plain step (:meth:`_plain_batch`), with the motion capture as the
        # position source: in one C call where the twin runs (``imu_batch``, its floats packed
        # once).
        self._batch = None
        if self.mocap is not None:
            self._batch = self._plain_batch
            if self._twin is not None:
                codec = self._hil_sensor
                self._batch = functools.partial(
                    native.module.imu_batch,
                    array("d", sum(self._twin_terms[:2], ()) + self._twin_terms[2]
                          + self._twin_terms[3]).tobytes(),
                    self.accel, self.gyro, self.magnetometer, self.barometer, codec, sysid,
                    compid, codec.msgid, codec._extra)
        # The slower sensors' common period: a step off it is none's sampling step.
        self._grid = math.gcd(self.magnetometer.every, self.barometer.every,
                              1 if self.mocap is None else self.mocap.every)
        self._dt_us = round(dt * 1e6)
        self._seed = seed
        self._k0 = 0                 # the step the sensors' schedules count from
        self.fault = None
        """Testing aid, set by the bridge for a step: ``"nan"`` sends a NaN gyro, ``"range"``
        an accelerometer beyond its full scale (the real samples are drawn all the same)."""
        self._odometry = FastFrame(mavlink.MAVLink_odometry_message)
        self._measure_due = None     # (k, position NED, Euler angles): after_send's to measure
        self._odometry_ready = {}    # measured step -> its ODOMETRY frame, on its way
        pose = [0.0] * 21
        for i, var in zip(_DIAGONAL, [sensors.mocap.position_std_m ** 2] * 3
                          + [sensors.mocap.attitude_std_rad ** 2] * 3):
            pose[i] = var
        # Velocity and rates are not measured: NaN, and NaN covariance ("unknown").
        self._odometry_tail = (_NAN,) * 6 + tuple(pose) + (_NAN,) * 21 + (
            mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, 0,
            mavlink.MAV_ESTIMATOR_TYPE_MOCAP, 100)

    def describe(self) -> str:
        """What the rung sends and the biases this seed drew (the start-up line's words)."""
        mocap = self.mocap
        source = (self.flow_deck.describe() if mocap is None else
                  f"ODOMETRY (motion capture) {self.mocap_rate_hz:g} Hz with "
                  f"{mocap.latency_steps} steps latency")
        return (f"sensing imu: HIL_SENSOR every step (magnetometer every {self.magnetometer.every}, "
                f"barometer every {self.barometer.every}), {source}; "
                f"turn-on bias FRD gyro {_triple(self.gyro.turn_on_bias)} rad/s, "
                f"accel {_triple(self.accel.turn_on_bias)} m/s^2")

    def restart_for_flight(self, k0: int) -> None:
        """Armed at step ``k0`` (its frames sent): from the next step on, every sensor as if
        powered up then on the seed's flight streams (``stream(seed, sensor, flight=True)``):
        noise restarted, bias random walks back at the turn-on bias, on-chip low-passes restarted
        on their noiseless input, the motion capture's delay line emptied, the slower sensors'
        schedules counted from ``k0`` (so they sample on the TRUTH grid, which counts from
        there too). The samples after ``k0`` are then the same whenever the vehicle was armed
        (``docs/design.md``, "State estimation in the loop")."""
        seed = self._seed
        for name in ("gyro", "accel", "barometer", "magnetometer"):
            getattr(self, name).restart(stream(seed, name, flight=True))
        # A measurement not yet taken would have been taken before the restart and dropped by
        # it (the delay line is emptied): drop it.
        self._measure_due = None
        self._odometry_ready.clear()
        if self.mocap is not None:
            self.mocap.restart(stream(seed, "mocap", flight=True))
        else:
            self.flow_deck.restart(stream(seed, "flow", flight=True),
                                   stream(seed, "tof", flight=True))
        self._k0 = k0

    def after_send(self) -> None:
        """The work of this step that its batch does not carry, once it has gone: the motion
        capture's measurement (noise and attitude) and its ODOMETRY's encoding, delivered
        ``latency_steps`` later (only with a latency of a step or more; without, the
        measurement is delivered in the same batch and :meth:`frames` takes it). The bridge
        calls it after sending; :meth:`frames` does it itself first if nobody did, so the
        frames are the same to the bit either way (the motion capture draws from its own
        stream, in the same order)."""
        due = self._measure_due
        if due is None:
            return
        self._measure_due = None
        sample = self.mocap.measure(*due)
        self._odometry_ready[sample[0]] = self._odometry_payload(sample)

    def _odometry_payload(self, sample) -> bytes:
        measured_k, north, east, down, mq = sample
        return self._odometry.body.pack((measured_k + self._k0) * self._dt_us, north, east, down,
                                        *mq, *self._odometry_tail)

    def _encode_odometry(self, sample) -> bytes:
        """ODOMETRY of ``sample``; its frame (and sequence number) made at delivery."""
        payload = self._odometry_ready.pop(sample[0], None) or self._odometry_payload(sample)
        return self._odometry.frame(*self._ids, payload)

    def _felt(self, impulse, q, f_frd, rates_flu) -> tuple:
        """The true specific force (FRD) and rates (FLU) with a touchdown's impulse: the
        velocity removed over the step as a mean force, R^T dv / dt, and the roll and pitch
        removed as a mean rate about body x and y (the module docstring)."""
        dvx, dvy, dvz, droll, dpitch = impulse
        k = 1.0 / self._dt
        ix, iy, iz = frames.world_to_body(*q, *frames.enu_to_ned(dvx * k, dvy * k, dvz * k))
        return ((f_frd[0] + ix, f_frd[1] + iy, f_frd[2] + iz),
                (rates_flu[0] + droll * k, rates_flu[1] + dpitch * k, rates_flu[2]))

    def _inertial(self, s, inputs, impulse=None) -> tuple:
        """The step's attitude (NED/FRD Euler angles and quaternion) and inertial samples:
        ``(roll, pitch, yaw, qw, qx, qy, qz, ax, ay, az, gx, gy, gz)``, the part of
        :meth:`frames` that the C twin transcribes (``inertial_fields``), but for a touchdown's
        ``impulse`` (:meth:`_felt`), which only this path adds."""
        roll, pitch, yaw = frames.euler_enu_flu_to_ned_frd(s[6], s[7], s[8])
        q = frames.euler_to_quat(roll, pitch, yaw)
        # The acceleration does not depend on the rotor command (only the rotors' rates do).
        d = self._derivative(s, s[12:16], inputs)
        if s[2] <= 0.0 and d[5] <= 0.0:
            fx, fy, fz = 0.0, 0.0, -self._g      # resting: the ground's reaction, level
        else:
            fx, fy, fz = frames.world_to_body(*q, *frames.enu_to_ned(d[3], d[4], d[5] + self._g))
        rates = s[9], s[10], s[11]
        if impulse is not None:
            (fx, fy, fz), rates = self._felt(impulse, q, (fx, fy, fz), rates)
        ax, ay, az = self.accel.sample(fx, fy, fz)
        gx, gy, gz = self.gyro.sample(*frames.flu_to_frd(*rates))
        return (roll, pitch, yaw, *q, ax, ay, az, gx, gy, gz)

    def _plain_batch(self, time_usec: int, s, inputs, state_frame: bytes) -> bytes:
        """The batch of a plain step, one on which no slower sensor samples and the motion
        capture neither measures nor delivers (:meth:`frames` decides), as one datagram: the
        state frame and HIL_SENSOR with this step's accelerometer and gyroscope and the
        magnetometer's and barometer's latest samples. The reference of the C twin
        ``imu_batch`` (``simulator/_native.c``), which hands back None, having drawn and changed
        nothing, before the sensors' first sample after a (re)start (their low-pass is primed in
        Python) and for a time or state frame not of the bridge's types."""
        roll, pitch, yaw, *q, ax, ay, az, gx, gy, gz = self._inertial(s, inputs)
        mx, my, mz = self.magnetometer.field_gauss
        baro = self.barometer
        return state_frame + self._hil_sensor.encode(
            *self._ids, time_usec, ax, ay, az, gx, gy, gz, mx, my, mz, baro.pressure_hpa, 0.0,
            baro.pressure_alt_m, baro.temperature_c, FIELDS_ACCEL | FIELDS_GYRO, 0)

    def frames(self, k: int, time_usec: int, s, inputs, state_frame: bytes,
               impulse=None) -> bytes | tuple:
        """The step's datagram: its frames back to back (ODOMETRY if due, the state, HIL_SENSOR),
        or unless :attr:`batched` the tuple of their datagrams in sending order.

        Parameters
        ----------
        k, time_usec : int
            The step and its simulation time, us.
        s : sequence of floats
            The plant state (ENU / FLU, ``simulator/dynamics.py``).
        inputs : sequence of floats
            The plant's inputs besides the rotor command acting now (the disturbances
            ``(d_phi, d_theta, d_psi, d_z)``), as ``Plant.step`` takes them.
        state_frame : bytes
            HIL_STATE_QUATERNION of the exact state (the bridge encodes it as on the paper rung),
            or ``b""`` on a step whose batch carries none (``HilBridge``: the truth's grid).
        impulse : tuple of 5 floats, optional
            ``Plant.contact_impulse`` of the step that led here: what the ground removed (that
            step's samples are computed in Python).
        """
        k_sensors = k - self._k0
        batch = self._batch
        if (batch is not None and impulse is None and self.fault is None and self.batched
                and k_sensors % self._grid and self._measure_due is None):
            line = self.mocap._line         # nothing to deliver now
            if not line or line[0][0] > k_sensors:
                datagram = batch(time_usec, s, inputs, state_frame)
                if datagram is not None:
                    return datagram
        twin, accel, gyro = self._twin, self.accel, self.gyro
        if twin is not None and impulse is None and (accel_in := accel.twin_inputs()) is not None:
            gyro_in = gyro.twin_inputs()    # primed with the accelerometer: both or neither
            constants, terms, accel_terms, gyro_terms = self._twin_terms
            roll, pitch, yaw, *q, ax, ay, az, gx, gy, gz = twin(
                s, inputs, constants, terms, *accel_in, accel_terms, *gyro_in, gyro_terms)
        else:
            roll, pitch, yaw, *q, ax, ay, az, gx, gy, gz = self._inertial(s, inputs, impulse)
        if self.fault == "nan":
            gx = gy = gz = _NAN
        elif self.fault == "range":
            az = -1.0e4         # about 1000 g: beyond any accelerometer's full scale
        updated = FIELDS_ACCEL | FIELDS_GYRO
        mag, baro = self.magnetometer, self.barometer
        if mag.sample(k_sensors, q):
            updated |= FIELDS_MAG
        if baro.sample(k_sensors, s[2]):
            updated |= FIELDS_BARO
        mx, my, mz = mag.field_gauss
        sensor = self._hil_sensor.encode(*self._ids, time_usec, ax, ay, az, gx, gy, gz,
                                         mx, my, mz, baro.pressure_hpa, 0.0, baro.pressure_alt_m,
                                         baro.temperature_c, updated, 0)
        if self.flow_deck is not None:
            deck = self.flow_deck.frames(k, self._k0, *body_motion(s, q), s[2])
            if self.batched:
                return b"".join(deck) + state_frame + sensor
            return _datagrams(*deck, state_frame, sensor)
        mocap = self.mocap
        if mocap.latency_steps < 1:
            sample = mocap.step(k_sensors, frames.enu_to_ned(s[0], s[1], s[2]),
                                (roll, pitch, yaw))
            odometry = None if sample is None else self._encode_odometry(sample)
        else:
            # Measured after the batch has gone (after_send); delivered pre-encoded.
            if self._measure_due is not None:
                self.after_send()       # a caller that does not call after_send
            sample = mocap.deliver(k_sensors)
            if k_sensors % mocap.every == 0:
                self._measure_due = (k_sensors, frames.enu_to_ned(s[0], s[1], s[2]),
                                     (roll, pitch, yaw))
            odometry = None if sample is None else self._encode_odometry(sample)
        if odometry is None:
            return state_frame + sensor if self.batched else _datagrams(state_frame, sensor)
        if self.batched:
            return odometry + state_frame + sensor
        return _datagrams(odometry, state_frame, sensor)


def _datagrams(*frames_: bytes) -> tuple:
    """The batch one message a datagram: its frames in order, an empty one (no state this step)
    left out."""
    return tuple(f for f in frames_ if f)


def _triple(v) -> str:
    return f"({v[0]:.6e}, {v[1]:.6e}, {v[2]:.6e})"
