"""The imu rung's HIL_STATE_QUATERNION (ground truth only) rides in the step's batch on the truth's
grid (50 Hz, counted as TRUTH is) and on every step until the peer has answered once, and the
watchdog's resend puts it back in for a peer adopted since (a restarted autopilot places home
from it). In process: a bridge and its sensors, no SITL (``docs/protocol.md``, "HIL link, imu
rung")."""
import socket

import pytest

from dobc_sitl_shared.config import load_sensors, load_vehicle
from dobc_sitl_shared.hil_codec import split_frames
from simulator.bridge import COMPID, SYSID, HilBridge
from simulator.disturbances import DisturbanceProfile
from simulator.noise import MeasurementNoise
from simulator.plant import Plant
from simulator.sensor_frames import ImuRung

HOME = (47.397742, 8.545594, 488.0)
STATE_ID, SENSOR_ID, ODOMETRY_ID = 115, 107, 331


def _ids(datagram: bytes) -> list:
    return [f[7] | (f[8] << 8) | (f[9] << 16) for f in split_frames(datagram)]


@pytest.fixture()
def bridge():
    vehicle = load_vehicle()
    plant = Plant(vehicle)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sensing = ImuRung(plant._f, vehicle.g, load_sensors(), 0, plant.dt, HOME[2], SYSID, COMPID)
    b = HilBridge(plant, DisturbanceProfile({}), MeasurementNoise(0, 1e-3, 1e-3), HOME, sock,
                  sensing=sensing)
    yield b
    sock.close()


def test_the_truth_goes_until_the_first_answer_then_on_its_grid(bridge):
    sent = {}
    for k in range(0, 130):
        bridge.k = k
        if k == 3:
            bridge._answered = True         # the peer's first answer came at step 2
        if k == 50:
            bridge.armed_k = 50             # armed: the grid counts from here, as TRUTH's
        sent[k] = _ids(bridge._step_frames(k * 1000))
        assert sent[k][-1] == SENSOR_ID
    with_state = [k for k, ids in sent.items() if STATE_ID in ids]
    assert with_state == [0, 1, 2, 20, 40, 50, 70, 90, 110]
    assert any(ODOMETRY_ID in ids for ids in sent.values())


def test_a_resend_to_a_new_peer_carries_the_truth_before_hil_sensor(bridge):
    bridge._answered = True
    bridge.k = 7
    frame = bridge._step_frames(7000)
    assert _ids(frame) == [SENSOR_ID]
    assert bridge._resend_frame(frame, 7000) is frame        # the same peer: byte for byte
    bridge._adopt(("127.0.0.1", 9))                           # a restarted autopilot
    again = bridge._resend_frame(frame, 7000)
    assert _ids(again) == [STATE_ID, SENSOR_ID] and again.endswith(frame)
    assert bridge._resend_frame(again, 7000) is again         # put in once


def test_each_step_s_disturbance_is_evaluated_once_ahead_and_is_the_one_both_use():
    """Once armed, the imu rung's bridge evaluates the next step's disturbance after the send
    (the batch's sensors need it before the next one): each scenario time once, in order, and
    the sensors and the plant of a step get the very inputs of the profile at its time. A real
    bridge run off lockstep (real time, 0.2 s), no peer."""
    from dobc_sitl_shared.signals import Profile

    vehicle = load_vehicle()
    plant = Plant(vehicle)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sensing = ImuRung(plant._f, vehicle.g, load_sensors(), 0, plant.dt, HOME[2], SYSID, COMPID)
    profile = DisturbanceProfile({"roll": Profile([("sine", 0.0, 10.0, 1e-4, 31.0, 0.2, 0.0)]),
                                  "z": Profile([("step", 0.05, 10.0, 0.01, 0.0, 0.0)])})
    asked, felt, prepared = [], {}, {}

    def disturbance(t):
        asked.append(t)
        return profile(t)

    frames, prepare = sensing.frames, plant.prepare
    b = HilBridge(plant, disturbance, MeasurementNoise(0, 1e-3, 1e-3), HOME, sock,
                  lockstep=False, sensing=sensing)
    sensing.frames = lambda k, t_us, s, inputs, *rest: (felt.__setitem__(k, inputs),
                                                         frames(k, t_us, s, inputs, *rest))[1]
    plant.prepare = lambda dist: (prepared.__setitem__(b.k, dist), prepare(dist))[1]
    b.armed_k = 0
    b.run(duration_s=0.2)
    sock.close()
    assert len(felt) == 200 and felt.keys() == prepared.keys()
    assert asked == [k * plant.dt for k in range(201)]          # each once, the next ahead
    for k, inputs in felt.items():
        assert inputs is prepared[k] and inputs == profile(k * plant.dt), k
    assert felt[100][0] != felt[101][0] and felt[100][3] == 0.01
