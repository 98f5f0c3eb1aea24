"""``autopilot``: the DOBC autopilot daemon for the SITL.

Receives the simulator's HIL state (UDP 4560+N), runs the position loop (eqs 24-26), the
backstepping attitude/altitude controller (eqs 20-23) and the selected disturbance observer at the
simulator's 1 kHz, answers with rotor commands, and serves ground stations over MAVLink as PX4 SITL
does: UDP 14550+N (QGroundControl) and 14540+N (MAVSDK, offboard APIs), system 1, component 1.
The links listen on 127.0.0.1 unless --listen says otherwise; --signing-key FILE turns on MAVLink 2
message signing on them (docs/security.md).
"""
from __future__ import annotations

import argparse
import signal
import sys

from dobc_sitl_shared.config import ConfigError, configs_dir, load_controller, load_vehicle, load_yaml, require

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    from dobc_sitl_shared.controllers import CONTROLLERS

    from .observers.registry import REGISTRY
    parser = argparse.ArgumentParser(
        prog="autopilot", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Example: autopilot --observer cdobc   (with 'simulator' running; then connect "
               "QGroundControl, or run 'gcs fly waypoint')")
    parser.add_argument("--observer", choices=sorted(REGISTRY),
                        help="disturbance observer at start (parameter DOB_OBSERVER; default "
                             "cdobc with backstepping, none with any other controller)")
    parser.add_argument("--controller", metavar="NAME", type=_controller_name,
                        default="backstepping",
                        help="controller at start (parameter CTRL_TYPE, which can change while "
                             "disarmed): " + ", ".join(CONTROLLERS) + "; default backstepping, "
                             "the paper's (docs/baselines.md)")
    parser.add_argument("--force-observer", action="store_true",
                        help="start with the translational force observer on (parameter "
                             "FOBS_ENABLE 1; issue 23, beyond the paper): it estimates the "
                             "horizontal force of eq. (1) (wind drag) and the position loop "
                             "compensates it; backstepping only")
    parser.add_argument("--instance", type=int, default=0,
                        help="SITL instance N: every default port + N (default 0)")
    parser.add_argument("--sim-port", type=int, help="the simulator's UDP port (default 4560 + N)")
    parser.add_argument("--sim-tcp", type=_tcp_address, metavar="[HOST:]PORT",
                        help="speak HIL over TCP as PX4 SITL does instead of UDP: connect to a "
                             "simulator serving HOST:PORT (host default 127.0.0.1), waiting up "
                             "to 30 s for it (docs/protocol.md, 'HIL link over TCP')")
    parser.add_argument("--gcs-ports", type=_port_list, metavar="P,P",
                        help="where the two ground-station links send until a ground station "
                             "writes to them (default 14550+N,14540+N; 0: nowhere)")
    parser.add_argument("--link-fds", type=_fd_list, metavar="FD,FD",
                        help="the two ground-station links' sockets, already bound and inherited "
                             "from the process that started us (what 'gcs --spawn' passes, so "
                             "that no other program can take their ports between choice and use)")
    parser.add_argument("--listen", metavar="ADDR", type=_ipv4, default=None,
                        help="the address the ground-station links listen on (default 127.0.0.1, "
                             "this machine only; 0.0.0.0: every interface, so that a ground "
                             "station on another machine can connect; use it with "
                             "--signing-key)")
    parser.add_argument("--signing-key", metavar="FILE",
                        help="MAVLink 2 signing on the ground-station links: sign everything "
                             "sent, accept only messages signed with this key (a file of 64 hex "
                             "digits, mode 0600, made by 'gcs keygen FILE'; docs/security.md)")
    parser.add_argument("--uid", type=_uid, metavar="N",
                        help="AUTOPILOT_VERSION.uid, which a ground station reads to know which "
                             "autopilot it talks to (default: the instance number)")
    parser.add_argument("--vehicle", help="vehicle YAML (default configs/vehicle/crazyflie2.yaml)")
    parser.add_argument("--controller-config", metavar="PATH",
                        help="controller YAML file or folder (default configs/controllers)")
    parser.add_argument("--config", help="autopilot settings YAML (default configs/autopilot.yaml)")
    parser.add_argument("--log", metavar="FILE.mcap",
                        help="record both links, both directions, at full rate to an MCAP file")
    parser.add_argument("--quiet", action="store_true", help="no status lines on stderr")
    return parser


def _controller_name(text: str) -> str:
    from .control.registry import check
    from .parameters import ParamError
    try:
        return check(text)
    except ParamError as exc:
        raise argparse.ArgumentTypeError(exc.reason) from None


def _int_list(text: str, what: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be two {what} separated by a comma") from None
    if len(values) != 2 or any(v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"must be two {what} (>= 0) separated by a comma")
    return values


def _port_list(text: str) -> list[int]:
    return _int_list(text, "port numbers")


def _fd_list(text: str) -> list[int]:
    return _int_list(text, "file descriptors")


def _ipv4(text: str) -> str:
    import ipaddress
    try:
        return str(ipaddress.IPv4Address(text))
    except ValueError:
        raise argparse.ArgumentTypeError("must be an IPv4 address such as 127.0.0.1 (this machine "
                                         "only) or 0.0.0.0 (every interface)") from None


def _tcp_address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 < number < 65536:
        raise argparse.ArgumentTypeError(f"{text!r}: must be [HOST:]PORT with PORT 1 to 65535, "
                                         "e.g. 4560 or 127.0.0.1:4560")
    return (host or "127.0.0.1", number)


def _uid(text: str) -> int:
    try:
        value = int(text, 0)
    except ValueError:
        value = -1
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError("must be an integer from 0 to 2**64 - 1")
    return value


def _links(args, ports, key=None, report=None, log=None):
    """The two ground-station links: inherited sockets, or our instance's ports bound here (on
    ``--listen``, default loopback); signed ones with ``key``."""
    from dobc_sitl_shared import udp
    from dobc_sitl_shared.protocol import LINK_NAMES

    from .daemon import GcsLink
    n = args.instance
    names, local_ports = LINK_NAMES, [p + n for p in ports["local_ports"]]
    remotes = args.gcs_ports or [p + n for p in ports["gcs_ports"]]
    if args.link_fds:
        socks = [udp.inherited(fd, f"the {name} link") for fd, name in zip(args.link_fds, names)]
    else:
        socks = []
        try:
            for port, name in zip(local_ports, names):
                socks.append(udp.bind(port, f"the autopilot's {name} ground-station link",
                                      host=args.listen or udp.LOOPBACK))
        except OSError:
            for sock in socks:
                sock.close()
            raise
    if key is None:
        return [GcsLink(name, sock, remote or None)
                for name, sock, remote in zip(names, socks, remotes)]
    from .link_signing import SignedGcsLink
    return [SignedGcsLink(name, sock, remote or None, key=key, link_id=i, report=report, log=log)
            for i, (name, sock, remote) in enumerate(zip(names, socks, remotes))]


def _off_loopback(links) -> list[str]:
    """The addresses of ``links`` that are not loopback ones ("0.0.0.0:18570")."""
    import ipaddress
    out = []
    for link in links:
        host, port = link.sock.getsockname()[:2]
        if not ipaddress.ip_address(host).is_loopback:
            out.append(f"{host}:{port}")
    return out



def _settings(path):
    path = path or configs_dir() / "autopilot.yaml"
    data = load_yaml(path)
    nav = require(data, "navigation", path, dict)
    links = require(data, "links", path, dict)
    keys = ("takeoff_alt_m", "climb_m_s", "cruise_m_s", "land_m_s", "acceptance_m", "rtl_alt_m",
            "land_detect_s", "hil_timeout_s", "offboard_timeout_s", "lockstep_timeout_s",
            "preflight_disarm_s")
    settings = {k: require(nav, k, path, float, "navigation") for k in keys}
    for key, value in settings.items():
        if value <= 0:
            raise ConfigError(path, f"navigation.{key}", "must be positive")
    ports = {"hil_port": require(links, "hil_port", path, int, "links"),
             "gcs_ports": require(links, "gcs_ports", path, list, "links"),
             "local_ports": require(links, "local_ports", path, list, "links"),
             "rate_bytes_s": require(links, "rate_bytes_s", path, list, "links")}
    for key in ("local_ports", "rate_bytes_s"):
        if len(ports["gcs_ports"]) != len(ports[key]):
            raise ConfigError(path, f"links.{key}", "needs one entry per gcs_ports entry")
    for key in ("gcs_ports", "local_ports", "rate_bytes_s"):
        if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in ports[key]):
            raise ConfigError(path, f"links.{key}", "expected a list of whole numbers >= 0")
    return settings, ports


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from dobc_sitl_shared import hil_codec
    from dobc_sitl_shared.protocol import rate_param

    from . import native
    from .commander import LOCKSTEP_SPEC, Commander
    from .daemon import Daemon, rate_specs
    from .flight_controller import FlightController
    from .parameters import ParamError
    from .services.router import Router
    try:
        vehicle_params = load_vehicle(args.vehicle)
        controller_config = load_controller(args.controller_config)
        settings, ports = _settings(args.config)
        if args.observer is None:
            args.observer = "cdobc" if args.controller == "backstepping" else "none"
        controller = FlightController(vehicle_params, controller_config, observer=args.observer,
                                      controller=args.controller)
        if args.force_observer:
            controller.params.set("FOBS_ENABLE", 1)
    except (ConfigError, ParamError) as exc:
        print(f"autopilot: {exc}", file=sys.stderr)
        return 2
    if args.listen and args.link_fds:
        print("autopilot: --listen has no effect with --link-fds (those sockets are bound "
              "already); bind them on the address wanted instead", file=sys.stderr)
        return 2
    key = report = None
    if args.signing_key:
        from dobc_sitl_shared.signing import KeyFileError, read_key

        from .services.signing_report import SigningReport
        try:
            key = read_key(args.signing_key)
        except KeyFileError as exc:
            print(f"autopilot: {exc}", file=sys.stderr)
            return 2
        report = SigningReport()
    n = args.instance
    log = open("/dev/null", "w") if args.quiet else sys.stderr
    try:
        links = _links(args, ports, key, report,
                       lambda text: print(f"autopilot: {text}", file=log, flush=True))
    except OSError as exc:
        print(f"autopilot: {exc.strerror or exc}", file=sys.stderr)
        return 2
    exposed = _off_loopback(links)
    if exposed and key is None:
        # Always printed (--quiet too): anyone who can reach these ports can fly the vehicle.
        print(f"autopilot: WARNING: the ground-station links listen on {', '.join(exposed)}, "
              "beyond this machine, without message signing: anyone who can reach them can "
              "command the vehicle; make a key with 'gcs keygen FILE' and pass --signing-key "
              "FILE (docs/security.md)", file=sys.stderr, flush=True)
    recorder = None
    if args.log:
        from .link_log import LinkRecorder
        try:
            recorder = LinkRecorder(args.log)
        except OSError as exc:
            print(f"autopilot: cannot write {args.log}: {exc.strerror}", file=sys.stderr)
            return 2
    controller.params.add([LOCKSTEP_SPEC, *rate_specs(ports["rate_bytes_s"])])
    for i, link in enumerate(links):
        link.set_rate(controller.params.get(rate_param(i)))
    commander = Commander(controller, settings)
    daemon = None

    def send(msg):
        daemon.send_gcs(msg)

    def send_stream(msg):
        daemon.send_stream(msg)

    router = Router(commander, send, controller.params, uid=n if args.uid is None else args.uid,
                    send_stream=send_stream, signing_report=report)
    commander.notify = router.statustext
    commander.listener = router.mission
    hil_port = args.sim_port if args.sim_port is not None else ports["hil_port"] + n
    hil_link = None
    if args.sim_tcp is not None:
        from .hil_tcp import connect
        try:
            hil_link = connect(*args.sim_tcp)
        except OSError as exc:
            print(f"autopilot: {exc}", file=sys.stderr)
            return 2
    daemon = Daemon(commander, router, hil_port, links, recorder=recorder, log=log,
                    hil_link=hil_link)
    controller.params.subscribe(daemon.on_param)

    def stop(*_):
        daemon.running = False

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    daemon.say(f"controller {args.controller}, observer {args.observer}; simulator at "
               f"127.0.0.1:{hil_port}; ground-station "
               "links " + ", ".join(f"{link.name} {link.sock.getsockname()[1]} -> "
                                    f"{link.default[1] if link.default else '(first writer)'}"
                                    for link in links)
               + (f" on {links[0].sock.getsockname()[0]}" if links else "")
               + ("; MAVLink signing on" if key is not None else "")
               + "; " + native.TWIN.describe(daemon.hil.compiled) + "; "
               + hil_codec.TWIN.describe(hil_codec.TWIN.available()))
    try:
        daemon.run()
    finally:
        daemon.close()
        if recorder is not None:
            recorder.close()
    daemon.say(f"stopped after {daemon.steps} control steps; datagrams received (malformed): "
               + ", ".join(f"{link.name} {link.datagrams} ({link.bad})" for link in links)
               + f"; HIL not from the simulator {daemon.foreign_hil}, malformed {daemon.bad_hil}"
               + (f"; {report.total} message(s) rejected for their signature"
                  if report is not None else "")
               + f"; estimator {commander.source.name}, inputs refused "
               + (", ".join(f"{why} {n}" for why, n in commander.source.estimator.rejected.items())
                  or "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
