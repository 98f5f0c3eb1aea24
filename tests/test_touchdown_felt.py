"""The imu rung's sensors feel a touchdown (``Plant.contact_impulse``, ``simulator/sensor_frames.py``).

The plant's ground stops a falling vehicle within one step and levels it, a contact force its
derivative does not contain. The accelerometer and gyro must see what the ground did, or an
estimator integrating them keeps the vehicle falling through the ground (the EKF's touchdown
false alarm, ``docs/design.md``, "The divergence check in closed loop"). Here a vehicle drops
from 5 cm at 0.5 m/s with its rotors stopped, tilted 0.05 rad in roll, and the velocity and roll
integrated from the noiseless sensors are compared with the truth: with the impulse they end
near zero, as the plant does; without it the integrated velocity is the touchdown speed.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared.config import load_sensors, load_vehicle
from simulator.plant import Plant
from simulator.sensor_frames import ImuRung

VEHICLE = load_vehicle()
EXACT = load_sensors(overrides={"noise_scale": 0.0, "bias_scale": 0.0})
DT = 0.001
ROLL0 = 0.05


def _drop(feel: bool, steps: int = 200):
    """Drop the vehicle; returns (integrated vertical velocity, integrated roll, touchdown speed,
    impulses the plant reported)."""
    plant = Plant(VEHICLE)
    plant.state = [0.0, 0.0, 0.05, 0.0, 0.0, -0.5, ROLL0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                   0.0, 0.0]
    rung = ImuRung(plant._f, VEHICLE.g, EXACT, 0, DT, 488.0, 1, 51)
    parser = mavlink.MAVLink(None)
    v_up, roll = -0.5, ROLL0
    impulses = 0
    for k in range(steps):
        impulse, plant.contact_impulse = plant.contact_impulse, None
        impulses += impulse is not None
        batch = rung.frames(k, k * 1000, plant.state, plant.zero_input, b"",
                            impulse if feel else None)
        msg = parser.parse_buffer(batch)[-1]
        if k:                          # the sample at k measures the step that led to it
            v_up += (-msg.zacc - VEHICLE.g) * DT      # level enough: FRD z is down
            roll += msg.xgyro * DT
        plant.step((0.0, 0.0, 0.0, 0.0), plant.zero_input)
    return v_up, roll, plant.touchdown_speed_m_s, impulses


def test_the_accelerometer_and_gyro_feel_the_ground_stop_the_vehicle():
    v_up, roll, speed, impulses = _drop(feel=True)
    assert 0.9 < speed < 1.2                     # it fell, about 1.1 m/s at touchdown
    # Integrated from the sensors, the vehicle has stopped and is level (the on-chip low-pass
    # delays the step from free fall to rest by 5.5 ms, 0.054 m/s of velocity, at most).
    assert abs(v_up) < 0.07, v_up
    assert abs(roll) < 2e-3, roll
    assert impulses == 1                         # resting after, the ground removes nothing new


def test_without_the_impulse_the_sensors_would_keep_the_vehicle_falling():
    v_up, roll, speed, _ = _drop(feel=False)
    assert v_up < -0.8 * speed
    assert abs(roll - ROLL0) < 2e-3
