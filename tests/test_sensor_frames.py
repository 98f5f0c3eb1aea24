"""The imu rung's frames (simulator/sensor_frames.py): the accelerometer reads the specific force
of the plant's own derivative, the gyro the body rates, both in FRD; HIL_SENSOR carries them in
SI units with PX4's fields_updated groups."""
import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import load_sensors, load_vehicle
from simulator.dynamics import Derivative
from simulator.rotors import hover_speed
from simulator.sensor_frames import ImuRung

VEHICLE = load_vehicle()
# Noise and biases off: the readings are the truth through the low-pass, which starts settled.
EXACT = load_sensors(overrides={"noise_scale": 0.0, "bias_scale": 0.0})


def _reading(state, dist=(0.0, 0.0, 0.0, 0.0), k=1):
    rung = ImuRung(Derivative(VEHICLE).__call__, VEHICLE.g, EXACT, 0, 0.001, 488.0, 1, 51)
    batch = rung.frames(k, k * 1000, state, dist, b"")     # one datagram: HIL_SENSOR last
    msg = mavlink.MAVLink(None).parse_buffer(batch)[-1]
    assert msg.get_type() == "HIL_SENSOR"
    return msg, rung


def test_tilted_in_flight_it_reads_the_thrust_and_the_vertical_force_in_frd():
    w = 1.1 * hover_speed(VEHICLE)
    phi, theta, psi, d_z = 0.3, -0.2, 1.0, 0.05
    state = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, phi, theta, psi, 0.5, -0.25, 0.125] + [w] * 4
    msg, rung = _reading(state, (0.0, 0.0, 0.0, d_z))
    thrust = 4.0 * VEHICLE.k_f * w * w
    q = frames.euler_to_quat(*frames.euler_enu_flu_to_ned_frd(phi, theta, psi))
    extra = frames.world_to_body(*q, 0.0, 0.0, -d_z / VEHICLE.m)
    expected = (extra[0], extra[1], extra[2] - thrust / VEHICLE.m)
    assert (msg.xacc, msg.yacc, msg.zacc) == pytest.approx(expected, abs=rung.accel.lsb)
    assert (msg.xgyro, msg.ygyro, msg.zgyro) == pytest.approx((0.5, 0.25, -0.125),
                                                              abs=rung.gyro.lsb)
    assert msg.fields_updated == 63 and msg.time_usec == 1000


def test_resting_on_the_ground_it_reads_minus_g_even_with_the_rotors_turning():
    state = [0.0] * 12 + [0.5 * hover_speed(VEHICLE)] * 4
    msg, rung = _reading(state, k=0)
    assert (msg.xacc, msg.yacc, msg.zacc) == pytest.approx((0.0, 0.0, -VEHICLE.g),
                                                           abs=rung.accel.lsb)
    assert msg.fields_updated == 63 | 448 | 6656
    assert msg.abs_pressure == pytest.approx(955.98, abs=0.01)         # ISA at 488 m
    assert msg.pressure_alt == pytest.approx(488.0, abs=0.01)
    assert math.hypot(msg.xmag, msg.ymag, msg.zmag) == pytest.approx(0.4836, abs=0.002)


def test_the_motion_capture_measured_after_the_send_gives_the_same_batches():
    """The bridge measures the motion capture once the batch has gone (``after_send``): the same
    datagrams to the bit (sequence numbers included) as a rung whose caller never calls it, over
    3000 steps with two restarts for the flight (one on a measuring step, whose sample on its
    way is dropped), and the ODOMETRY samples are a bare ``Mocap.step``'s, same stream."""
    import random

    from simulator.mocap import Mocap
    from simulator.sensor_noise import stream

    sensors = load_sensors()
    rungs = [ImuRung(Derivative(VEHICLE).__call__, VEHICLE.g, sensors, 3, 0.001, 488.0, 1, 51)
             for _ in range(2)]
    bare = Mocap(sensors.mocap, stream(3, "mocap"), 0.001)
    assert rungs[0].mocap.latency_steps >= 1        # the deferred path is the default's
    rng = random.Random(1)
    state = [0.0, 0.0, 1.0] + [0.0] * 9 + [hover_speed(VEHICLE)] * 4
    odometry, seqs = 0, []
    for k in range(3000):
        state = [v + rng.gauss(0, 1e-3) for v in state]
        sent = [rung.frames(k, k * 1000, state, (0.0,) * 4, b"") for rung in rungs]
        rungs[0].after_send()
        assert sent[0] == sent[1], k
        msgs = mavlink.MAVLink(None).parse_buffer(sent[0])
        seqs += [m.get_seq() for m in msgs if m.get_type() == "ODOMETRY"]
        if k < 1500:
            roll, pitch, yaw = frames.euler_enu_flu_to_ned_frd(*state[6:9])
            sample = bare.step(k, frames.enu_to_ned(*state[:3]), (roll, pitch, yaw))
            if sample is not None:
                m = msgs[0]
                assert m.get_type() == "ODOMETRY" and m.time_usec == sample[0] * 1000
                assert (m.x, m.y, m.z) == pytest.approx(sample[1:4], abs=1e-6)
                odometry += 1
            else:
                assert len(msgs) == 1
        if k in (1500, 2000):       # 2000: a measuring step (the sample is dropped)
            for rung in rungs:
                rung.restart_for_flight(k)
    assert odometry == 149
    # A frame's sequence number is taken when it is sent: a dropped sample takes none.
    assert seqs == [i & 0xFF for i in range(len(seqs))]
