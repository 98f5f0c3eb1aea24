"""``simulator``: the quadrotor plant of the paper behind a PX4-style HIL link.

Simulates the Crazyflie 2.0 model of eqs (1) to (7) (ENU world, SI units) at 1 ms with RK4, with
the scenario's matched disturbance torques and measurement noise (and, where the scenario asks,
rotor drag, ground effect and wind, rotor faults, battery sag and payloads:
docs/disturbances.md), and exchanges
HIL_STATE_QUATERNION / HIL_ACTUATOR_CONTROLS with an autopilot over UDP, in lockstep by default.
With ``--sensing imu`` it sends PX4's sensor-level messages instead (HIL_SENSOR every step,
motion capture as ODOMETRY, the state as ground truth only; docs/protocol.md).
Runs until stopped (Ctrl-C) or until ``--duration`` seconds of simulation time.
"""
from __future__ import annotations

import argparse
import math
import signal
import sys
from dataclasses import replace

from dobc_sitl_shared import hil_codec, udp
from dobc_sitl_shared.config import (
    AERO_TERMS,
    MODEL_ERROR_KEYS,
    POSITION_SOURCES,
    SENSING_RUNGS,
    ConfigError,
    apply_model_error,
    check_aerodynamics,
    check_model_error,
    check_wind,
    load_scenario,
    load_sensors,
    load_vehicle,
)

from . import native
from .bridge import COMPID, SYSID, TRUTH_EVERY, HilBridge
from .disturbances import DisturbanceProfile
from .faults import FaultInputs, FaultSchedule, PlantWithFaults
from .noise import MeasurementNoise
from .plant import Plant
from .sensor_frames import ImuRung
from .wind import DisturbanceAndWind, Wind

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


def _model_error(text: str) -> dict:
    """``m=1.2,ix=0.8`` -> ``{"m": 1.2, "ix": 0.8}``, checked as a scenario's ``model_error``."""
    scales = {}
    for item in (t.strip() for t in text.split(",")):
        name, sep, value = item.partition("=")
        try:
            scales[name.strip()] = float(value) if sep else None
        except ValueError:
            scales[name.strip()] = value
        if not sep:
            raise argparse.ArgumentTypeError(f"{item!r} is not NAME=SCALE (names: "
                                             f"{', '.join(MODEL_ERROR_KEYS)})")
    try:
        return check_model_error(scales, "--model-error", "value")
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--model-error: value")
                                         .lstrip(".: ")) from None


def _aero_terms(text: str) -> dict:
    """``rotor_drag,ground_effect`` -> those terms on, the others off; ``none`` -> {} (the
    paper's plant)."""
    if text.strip() == "none":
        return {}
    terms = [t.strip() for t in text.split(",")]
    unknown = [t for t in terms if t not in AERO_TERMS]
    if unknown:
        raise argparse.ArgumentTypeError(f"{unknown[0]!r} is not a term: give 'none' or some of "
                                         f"{', '.join(AERO_TERMS)}, comma-separated")
    return check_aerodynamics({t: True for t in terms}, "--aerodynamics")


def _enu(text: str) -> list:
    """``3,0,0`` -> [3.0, 0.0, 0.0] (E, N, U, m/s)."""
    try:
        values = [float(t) for t in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"must be three numbers E,N,U in m/s (e.g. 3,0,0), "
                                         f"got {text!r}")
    return values


def _non_negative(kind):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a {'whole ' if kind is int else ''}number, "
                                             f"got {text!r}") from None
        if not value >= 0:
            raise argparse.ArgumentTypeError(f"must be 0 or more, got {text}")
        return value
    return parse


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
    sensing = parser.add_argument_group(
        "sensing", "what the plant's state becomes on the wire (overrides the scenario's "
        "'sensing', default paper)")
    sensing.add_argument("--sensing", choices=SENSING_RUNGS,
                         help="paper: the measured state in HIL_STATE_QUATERNION with Table 1's "
                              "noise; imu: HIL_SENSOR at 1 kHz from the Crazyflie's sensor models, "
                              "motion capture as ODOMETRY, the state as ground truth only")
    sensing.add_argument("--mocap-latency-ms", type=_non_negative(float), metavar="MS",
                         help="imu rung: the motion capture's latency (scenario key "
                              "sensors.mocap.latency_s; default configs/vehicle/crazyflie2.yaml's)")
    sensing.add_argument("--position-source", choices=POSITION_SOURCES,
                         help="imu rung: the position source, motion capture (ODOMETRY) or the "
                              "Flow deck (HIL_OPTICAL_FLOW and DISTANCE_SENSOR, no absolute "
                              "horizontal position; scenario key sensors.position_source; "
                              "default mocap)")
    sensing.add_argument("--corrupt-truth-state", action="store_true",
                         help="imu rung, testing aid: once armed, HIL_STATE_QUATERNION (ground "
                              "truth there) is metres off; TRUTH stays exact")
    sensing.add_argument("--message-per-datagram", action="store_true",
                         help="imu rung: send each step's batch one message a datagram, as a "
                              "simulator written for PX4 does (default: the batch in one "
                              "datagram, docs/protocol.md)")
    sensing.add_argument("--bad-imu-at", type=_non_negative(float), metavar="S",
                         help="imu rung, testing aid: from this scenario time, 3 HIL_SENSORs "
                              "with a NaN gyro, then 2 with the accelerometer beyond full scale")
    air = parser.add_argument_group(
        "aerodynamics and wind", "override the scenario's 'aerodynamics' and the mean of its "
        "'wind' (docs/disturbances.md); the coefficients come from the vehicle file")
    air.add_argument("--aerodynamics", type=_aero_terms, metavar="TERMS",
                     help=f"'none' (the paper's plant) or the terms on, comma-separated: "
                          f"{', '.join(AERO_TERMS)}")
    air.add_argument("--wind", type=_enu, metavar="E,N,U",
                     help="the mean wind, m/s ENU (the scenario's ramp, steps, turbulence and "
                          "gusts stay); needs a drag term on")
    robust = parser.add_argument_group(
        "robustness factors", "each overrides the scenario key of the same name (defaults: the "
        "scenario's, which default to none); the autopilot is not told")
    robust.add_argument("--model-error", type=_model_error, metavar="NAME=SCALE[,...]",
                        help="simulate a vehicle whose parameters are scaled against the one the "
                             f"autopilot is tuned for; names: {', '.join(MODEL_ERROR_KEYS)} "
                             "(e.g. m=1.2,ix=0.8: 20 %% heavier, 20 %% less roll inertia)")
    robust.add_argument("--loop-delay", type=_non_negative(int), metavar="STEPS",
                        help="extra whole steps between the autopilot's answer and the plant "
                             "applying it (scenario key loop_delay_steps)")
    robust.add_argument("--disturbance-scale", type=_non_negative(float), metavar="K",
                        help="multiply every disturbance component by K")
    robust.add_argument("--noise-scale", type=_non_negative(float), metavar="K",
                        help="multiply the position and velocity noise variances by K")
    return parser


def _override(option, scenario_value):
    """The command-line value where given, else the scenario's."""
    return scenario_value if option is None else option


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        model_error = scenario.model_error if args.model_error is None else args.model_error
        vehicle = apply_model_error(load_vehicle(args.vehicle), model_error)
        disturbance_scale = _override(args.disturbance_scale, scenario.disturbance_scale)
        disturbance = DisturbanceProfile.from_config(scenario.disturbance, scenario.path,
                                                     disturbance_scale)
        aerodynamics = (scenario.aerodynamics if args.aerodynamics is None
                        else args.aerodynamics or None)
        wind = scenario.wind
        if args.wind is not None:
            wind = {**(wind or {}), "mean_enu_m_s": args.wind}
        if wind is not None:
            wind = check_wind(wind, "--wind" if args.wind is not None else scenario.path,
                              aerodynamics)
        if aerodynamics and aerodynamics["ground_effect"] and not vehicle.r_rotor > 0.0:
            raise ConfigError(args.vehicle or "the vehicle file", "r_rotor", "must be positive "
                              "with ground_effect on (the rotor radius, m)")
        # The plant's rotor speeds, for a battery's energy: the plant is built below.
        faults = (FaultSchedule(scenario.faults, scenario.payload, vehicle, lambda: plant.omega,
                                scenario.path) if scenario.faults or scenario.payload else None)
    except ConfigError as exc:
        print(f"simulator: {exc}", file=sys.stderr)
        return 2
    noise_cfg = scenario.noise
    noise_scale = _override(args.noise_scale, scenario.noise_scale)
    var_pos, var_vel = noise_cfg["var_pos_m2"], noise_cfg["var_vel_m2_s2"]
    if noise_scale != 1.0:
        var_pos, var_vel = var_pos * noise_scale, var_vel * noise_scale
    noise = MeasurementNoise(args.seed, var_pos, var_vel, noise_cfg["hold_s"], noise_cfg["enabled"])
    delay = _override(args.loop_delay, scenario.loop_delay_steps)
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
    plant = (Plant if faults is None else PlantWithFaults)(vehicle, aerodynamics=aerodynamics)
    if aerodynamics is not None:     # the plant's inputs: the disturbances, then the wind
        disturbance = DisturbanceAndWind(disturbance,
                                         Wind(wind, plant.dt, args.seed) if wind else None)
    if faults is not None:           # then the fault vector (simulator/faults.py)
        disturbance = FaultInputs(disturbance, faults)
    sensing = None
    if _override(args.sensing, scenario.sensing) == "imu":
        try:
            sensors = load_sensors(args.vehicle, scenario.sensors)
            if args.mocap_latency_ms is not None:
                sensors = replace(sensors, mocap=replace(sensors.mocap,
                                                         latency_s=args.mocap_latency_ms / 1000.0))
            if args.position_source is not None:
                sensors = replace(sensors, position_source=args.position_source)
            # The plant's own derivative: the accelerometer feels whatever forces it integrates.
            sensing = ImuRung(plant._f, vehicle.g, sensors, args.seed, plant.dt, home[2], SYSID,
                              COMPID, batched=not args.message_per_datagram)
        except (ConfigError, ValueError) as exc:
            print(f"simulator: {exc}", file=sys.stderr)
            sock.close()
            return 2
    # A scenario for identification asks for the truth at full rate (docs/frequency.md).
    truth_every = (TRUTH_EVERY if scenario.log_rate_hz is None
                   else max(1, round(1.0 / (scenario.log_rate_hz * plant.dt))))
    bridge = HilBridge(plant, disturbance, noise, home, sock,
                       lockstep=not args.no_lockstep, speed=args.speed,
                       drop_every=args.drop_every, log=log, loop_delay_steps=delay,
                       truth_every=truth_every, sensing=sensing,
                       corrupt_truth=args.corrupt_truth_state and sensing is not None,
                       bad_imu_at_s=args.bad_imu_at if sensing is not None else None)

    def stop(*_):
        bridge.running = False

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    print(f"simulator: scenario {scenario.name}, seed {args.seed}, listening on 127.0.0.1:{port}, "
          f"{'lockstep' if not args.no_lockstep else 'wall clock'}, speed "
          f"{'max' if args.speed is None else args.speed}; {native.TWIN.describe(bridge.plant.compiled)}; "
          f"{hil_codec.TWIN.describe(hil_codec.TWIN.available())}; waiting for the autopilot",
          file=log, flush=True)
    if sensing is not None:
        print(f"simulator: {sensing.describe()}", file=log, flush=True)
    factors = [f"model error {model_error}" if model_error else "",
               f"loop delay {delay} steps" if delay else "",
               f"disturbances x{disturbance_scale:g}" if disturbance_scale != 1.0 else "",
               f"noise variances x{noise_scale:g}" if noise_scale != 1.0 else ""]
    if any(factors):
        print(f"simulator: robustness factors: {', '.join(f for f in factors if f)}", file=log,
              flush=True)
    if aerodynamics is not None:
        on = [term for term, value in aerodynamics.items() if value]
        print(f"simulator: aerodynamics {', '.join(on) or 'with every term off'}; "
              f"{disturbance.wind.describe() if disturbance.wind else 'still air'}", file=log,
              flush=True)
    if faults is not None:
        print(f"simulator: {faults.describe()} (the plant steps in Python while one is active)",
              file=log, flush=True)
    stats = bridge.run(args.duration)
    print(f"simulator: stopped at t={bridge.plant.t:.3f}s after {stats.steps} steps, "
          f"{stats.resends} resends, {stats.bad_datagrams} malformed datagrams", file=log, flush=True)
    bridge.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
