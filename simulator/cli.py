"""``simulator``: the quadrotor plant of the paper behind a PX4-style HIL link.

Simulates the Crazyflie 2.0 model of eqs (1) to (7) (ENU world, SI units) at 1 ms with RK4, with
the scenario's matched disturbance torques and measurement noise, and exchanges
HIL_STATE_QUATERNION / HIL_ACTUATOR_CONTROLS with an autopilot over UDP, in lockstep by default.
Runs until stopped (Ctrl-C) or until ``--duration`` seconds of simulation time.
"""
from __future__ import annotations

import argparse
import signal
import sys

from shared.config import ConfigError, load_scenario, load_vehicle
from shared import udp

from . import native
from .bridge import TRUTH_EVERY, HilBridge
from .disturbances import DisturbanceProfile
from .noise import MeasurementNoise
from .plant import Plant

__all__ = ["main", "build_parser"]

BASE_PORT = 4560


def _speed(text: str):
    if text == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError("must be 'max' or a positive number, e.g. 1 or 10") from None
    if value <= 0:
        raise argparse.ArgumentTypeError("must be positive")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="simulator", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Example: simulator --scenario waypoint --seed 3 --speed max   "
               "(then, in another terminal: autopilot --observer cdobc)")
    parser.add_argument("--scenario", default="trajectory",
                        help="attitude, waypoint, trajectory or a YAML path: sets the disturbances, "
                             "the noise and the home position (default: trajectory)")
    parser.add_argument("--vehicle", help="vehicle YAML (default: configs/vehicle/crazyflie2.yaml)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the measurement noise (default 0)")
    parser.add_argument("--instance", type=int, default=0,
                        help="SITL instance N: listen on 4560+N (default 0)")
    parser.add_argument("--port", type=int, help="UDP port to listen on (default 4560 + instance)")
    parser.add_argument("--socket-fd", type=int, metavar="FD",
                        help="listen on this already-bound UDP socket, inherited from the process "
                             "that started us (what 'gcs --spawn' passes), instead of --port")
    parser.add_argument("--speed", type=_speed, default=1.0,
                        help="'max' (as fast as the lockstep exchange allows) or a factor of real "
                             "time (default 1)")
    parser.add_argument("--no-lockstep", action="store_true",
                        help="run the physics on the wall clock at 1 kHz with the latest command held")
    parser.add_argument("--duration", type=float, help="stop after this many seconds of simulation time")
    parser.add_argument("--drop-every", type=int, default=0, metavar="N",
                        help="testing aid: drop every N-th state datagram (0: none)")
    parser.add_argument("--quiet", action="store_true", help="no status lines on stderr")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        vehicle = load_vehicle(args.vehicle)
        scenario = load_scenario(args.scenario)
        disturbance = DisturbanceProfile.from_config(scenario.disturbance, scenario.path)
    except ConfigError as exc:
        print(f"simulator: {exc}", file=sys.stderr)
        return 2
    noise_cfg = scenario.noise
    noise = MeasurementNoise(args.seed, noise_cfg["var_pos_m2"], noise_cfg["var_vel_m2_s2"],
                             noise_cfg["hold_s"], noise_cfg["enabled"])
    home = (scenario.home["lat_deg"], scenario.home["lon_deg"], scenario.home["alt_m"])
    log = open("/dev/null", "w") if args.quiet else sys.stderr
    try:
        if args.socket_fd is not None:
            sock = udp.inherited(args.socket_fd, "the HIL socket")
        else:
            sock = udp.bind(args.port if args.port is not None else BASE_PORT + args.instance,
                            "the simulator's HIL port", "use --instance N or --port to move it")
    except OSError as exc:
        print(f"simulator: {exc.strerror or exc}", file=sys.stderr)
        return 2
    port = sock.getsockname()[1]
    plant = Plant(vehicle)
    # A scenario for identification asks for the truth at full rate (docs/frequency.md).
    truth_every = (TRUTH_EVERY if scenario.log_rate_hz is None
                   else max(1, round(1.0 / (scenario.log_rate_hz * plant.dt))))
    bridge = HilBridge(plant, disturbance, noise, home, sock,
                       lockstep=not args.no_lockstep, speed=args.speed,
                       drop_every=args.drop_every, log=log, truth_every=truth_every)

    def stop(*_):
        bridge.running = False

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    print(f"simulator: scenario {scenario.name}, seed {args.seed}, listening on 127.0.0.1:{port}, "
          f"{'lockstep' if not args.no_lockstep else 'wall clock'}, speed "
          f"{'max' if args.speed is None else args.speed}; {native.TWIN.describe(bridge.plant.compiled)}; "
          "waiting for the autopilot", file=log, flush=True)
    stats = bridge.run(args.duration)
    print(f"simulator: stopped at t={bridge.plant.t:.3f}s after {stats.steps} steps, "
          f"{stats.resends} resends, {stats.bad_datagrams} malformed datagrams", file=log, flush=True)
    bridge.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
