"""Time the simulator's frames of one step on each sensing rung, in CPython, on this machine.

What a rung costs the simulator per 1 ms step before it waits for the answer: building the step's
datagrams (``HilBridge._state_frame`` on the paper rung; ``simulator/sensor_frames.py``'s batch on
the imu rung: ODOMETRY at 100 Hz, the exact state at 50 Hz as in flight, HIL_SENSOR with the
sensor models) and sending them over loopback UDP. The states replayed are those of the closed-loop hover of
``controller_step.py``, timed like the other benchmarks (best time of each chunk over the
repeats). Each rung uses the C twins where built (the paper rung's state frame, the imu rung's
state frame and inertial sensors, ``simulator/_native.c``); the imu rung is timed a second time
all in Python (``DOBC_PURE_PYTHON=1`` times the paper rung in Python too).

Run: ``python benchmarks/sensing_step.py [--steps N] [--repeat N]``.
"""
from __future__ import annotations

import argparse
import socket
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from controller_step import best_time, record  # noqa: E402

from dobc_sitl_shared.config import load_controller, load_sensors, load_vehicle  # noqa: E402
from simulator.bridge import COMPID, SYSID, HilBridge  # noqa: E402
from simulator.disturbances import DisturbanceProfile  # noqa: E402
from simulator.noise import MeasurementNoise  # noqa: E402
from simulator.plant import Plant  # noqa: E402
from simulator.sensor_frames import ImuRung  # noqa: E402

HOME = (47.397742, 8.545594, 488.0)


def _bridge(vehicle, imu: bool, compiled: bool | None = None):
    plant = Plant(vehicle, compiled=compiled)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 16)  # overflow: dropped, not kept
    sensing = ImuRung(plant._f, vehicle.g, load_sensors(), 0, plant.dt, HOME[2], SYSID,
                      COMPID, compiled=compiled) if imu else None
    bridge = HilBridge(plant, DisturbanceProfile({}), MeasurementNoise(0, 1e-3, 1e-3), HOME, sock,
                       sensing=sensing)
    bridge.peer = sink.getsockname()
    bridge.armed_k = 0
    bridge._answered = True      # as in flight: the imu rung's truth then on its 50 Hz grid
    return bridge, sink


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    vehicle = load_vehicle()
    flight, _ = record(vehicle, load_controller(), args.steps)
    states = [(k, list(s)) for k, (_, s, _, _) in enumerate(flight)]
    for name, imu, compiled in (("paper", False, None), ("imu", True, None),
                                ("imu", True, False)):
        bridge, sink = _bridge(vehicle, imu, compiled)

        def build(chunk, bridge=bridge):
            for k, s in chunk:
                bridge.k = k
                bridge.plant.state = s
                bridge._step_frames(k * 1000)

        def build_and_send(chunk, bridge=bridge):
            for k, s in chunk:
                bridge.k = k
                bridge.plant.state = s
                bridge._send(bridge._step_frames(k * 1000))

        built = best_time(build, states, args.repeat)
        sent = best_time(build_and_send, states, args.repeat)
        print(f"{name:5s} rung: frames {built:6.2f} us, frames and sends {sent:6.2f} us per step "
              f"(best of {args.repeat} x {len(states)} steps; plant in "
              f"{'C' if bridge.plant.compiled else 'Python'}, imu sensors in "
              f"{'C' if imu and bridge.sensing._twin else 'Python' if imu else '-'})")
        bridge.close()
        sink.close()


if __name__ == "__main__":
    main()
