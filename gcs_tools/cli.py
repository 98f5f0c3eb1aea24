"""``gcs``: a command-line ground station for the DOBC SITL.

Scripts the paper's missions against a running autopilot (or one it spawns), uploads and downloads
missions in QGroundControl's formats, reads and sets parameters, records MAVLink to MCAP, turns
logs into metrics, figures and a side-by-side comparison of the disturbance observers, and
analyses every controller in the frequency domain (gcs analyze predict | identify).

Every command that talks to an autopilot takes --connect URL (default udpin:127.0.0.1:14550, the
autopilot's QGroundControl link) or --instance N (the N-th SITL: port 14550+N), and
--signing-key FILE for an autopilot that signs its links ('gcs keygen FILE' makes a key;
docs/security.md). Failures exit non-zero with a one-line reason.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time

from dobc_sitl_shared import px4_modes
from dobc_sitl_shared.controllers import CONTROLLERS, CTRL_TYPE
from dobc_sitl_shared.estimators import ESTIMATORS

from . import strict_json

__all__ = ["main", "build_parser"]

MODES = px4_modes.BY_NAME


class CliError(Exception):
    """A one-line failure reason for the user."""


def _link_parent() -> argparse.ArgumentParser:
    """The options of every command that talks to an autopilot (accepted after the command)."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--connect", metavar="URL",
                   help="pymavlink URL of the autopilot (default udpin:127.0.0.1:14550+instance)")
    p.add_argument("--instance", type=int, default=0, help="SITL instance N (default 0)")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds to wait for the autopilot's heartbeat (default 10)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing with the key in FILE ('gcs keygen FILE' makes one): "
                        "sign what we send, accept only messages signed with it; with --spawn "
                        "the spawned autopilot gets the same key (docs/security.md)")
    p.add_argument("--retries", type=_retries, default=None, metavar="N",
                   help="times a request nobody answered is sent again (default 5, the "
                        "MAVLink mission guide's); raise it on a lossy link: at 20 %% loss each "
                        "way one request in 500 fails after 5 retries, one in 10 million after 15")
    return p


def _retries(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number of retries, 0 or more, not {text!r}")
    return n


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gcs", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    link = [_link_parent()]

    p = sub.add_parser("params", help="list, get or set parameters")
    psub = p.add_subparsers(dest="action", required=True)
    psub.add_parser("list", help="print every parameter", parents=link)
    g = psub.add_parser("get", help="print one parameter", parents=link)
    g.add_argument("name")
    s = psub.add_parser("set", help="set one parameter (refusals print the autopilot's reason)",
                        parents=link)
    s.add_argument("name")
    s.add_argument("value", type=float)

    for name, helptext in (("arm", "arm the motors"), ("disarm", "disarm the motors"),
                           ("land", "land where the vehicle is")):
        p = sub.add_parser(name, help=helptext, parents=link)
        if name in ("arm", "disarm"):
            p.add_argument("--force", action="store_true", help="skip the checks (p2 = 21196)")
    p = sub.add_parser("mode", help=f"switch flight mode: {', '.join(MODES)}", parents=link)
    p.add_argument("name", type=str.upper, choices=sorted(MODES))
    p = sub.add_parser("takeoff", help="take off to ALT metres above home", parents=link)
    p.add_argument("alt", type=float)

    p = sub.add_parser("mission", help="upload, download or clear the mission")
    msub = p.add_subparsers(dest="action", required=True)
    u = msub.add_parser("upload", help="upload a QGroundControl .plan or QGC WPL 110 file",
                        parents=link)
    u.add_argument("file")
    d = msub.add_parser("download", help="download to FILE (.plan or .waypoints/.txt), or print",
                        parents=link)
    d.add_argument("file", nargs="?")
    msub.add_parser("clear", help="clear the mission", parents=link)

    p = sub.add_parser("fly", help="fly one of the paper's missions to its end", parents=link,
                       description="Fly a scenario: arm, take off, mission or setpoint stream, "
                                   "land; show progress; print a summary of the metrics.")
    p.add_argument("scenario", help="attitude, waypoint, trajectory or a scenario YAML path")
    p.add_argument("--spawn", action="store_true",
                   help="start a simulator and an autopilot of our own on free ports, stop them after")
    p.add_argument("--observer",
                   help="observer for --spawn (cdobc, oebdobc, eidbc, tddobc, udebc, none; "
                        "default cdobc with backstepping, none with another --controller)")
    p.add_argument("--controller", choices=CONTROLLERS,
                   help="controller (CTRL_TYPE, set before arming): " + ", ".join(CONTROLLERS)
                        + "; default: the autopilot's (backstepping when spawned)")
    p.add_argument("--controller-config", metavar="PATH",
                   help="for --spawn: the autopilot's controller gains, a folder of YAML files "
                        "like configs/controllers (a copy with one file edited: the firmware "
                        "PID's limits raised, say; docs/baselines.md)")
    p.add_argument("--seed", type=int, default=0, help="noise seed for --spawn (default 0)")
    p.add_argument("--force-observer", action="store_true",
                   help="fly with the translational force observer on (FOBS_ENABLE 1, set "
                        "before arming; issue 23): it estimates eq. (1)'s horizontal force "
                        "(wind drag) and the position loop compensates it; backstepping only")
    p.add_argument("--estimator", choices=ESTIMATORS,
                   help="state estimator (EST_TYPE) instead of the scenario's 'estimator'")
    p.add_argument("--speed", default="max", help="simulation speed for --spawn: max or a factor")
    p.add_argument("--log", metavar="FILE.mcap", help="record the flight (default: a temporary file)")
    p.add_argument("--json", action="store_true", help="print the metrics object as the last line")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--live", nargs="?", const="127.0.0.1:8765", metavar="[HOST:]PORT",
                   help="serve the flight live over the Foxglove WebSocket protocol (default "
                        "127.0.0.1:8765; open it in Foxglove with docs/foxglove/dobc-flight.json): "
                        "the log's topics, thinned to --live-rate, never the log (docs/logs.md)")
    p.add_argument("--live-rate", type=float, default=20.0, metavar="HZ",
                   help="most messages a second of wall time per live stream (default 20)")

    p = sub.add_parser("live", help="serve a running SITL's flight live to Foxglove", parents=link,
                       description="Listen to an autopilot (--connect, --instance) and serve what "
                                   "it sends, with the 3D view and the figures' signals, over the "
                                   "Foxglove WebSocket protocol until Ctrl-C (docs/logs.md, "
                                   "'Watching a flight live'). Sets nothing on the vehicle.")
    p.add_argument("address", nargs="?", default="127.0.0.1:8765", metavar="[HOST:]PORT",
                   help="where to serve (default 127.0.0.1:8765, Foxglove's default)")
    p.add_argument("--scenario", help="draw this scenario's reference path and way-points")
    p.add_argument("--log", metavar="FILE.mcap", help="also record what is served")
    p.add_argument("--duration", type=float, help="stop after this many seconds of wall time")
    p.add_argument("--live-rate", type=float, default=20.0, metavar="HZ",
                   help="most messages a second of wall time per stream (default 20)")

    p = sub.add_parser("log", help="record, analyse, plot and export MCAP logs")
    lsub = p.add_subparsers(dest="action", required=True)
    r = lsub.add_parser("record", help="record whatever MAVLink arrives until stopped",
                        parents=link)
    r.add_argument("out")
    r.add_argument("--duration", type=float, help="stop after this many seconds of wall time")
    m = lsub.add_parser("metrics", help="metrics of a flight log")
    m.add_argument("file")
    m.add_argument("--json", action="store_true", help="print JSON only")
    m.add_argument("--gust-start", type=float, metavar="S",
                   help="scenario time of the gust the gust metrics measure from (default: the "
                        "first of the logged scenario's wind.gusts, where that scenario loads; "
                        "docs/metrics.md)")
    pl = lsub.add_parser("plot", help="the paper's figures from a flight log")
    pl.add_argument("file")
    pl.add_argument("--out", required=True, help="output directory")
    e = lsub.add_parser("export", help="export a log to .tlog or CSV")
    e.add_argument("file")
    e.add_argument("--to", required=True, choices=("tlog", "csv"))
    e.add_argument("--out", help="output path (default beside the input)")

    p = sub.add_parser("compare", help="fly every observer x scenario combination and report",
                       description="Fly each combination through spawned SITLs (several at once), "
                                   "write DIR/report.md, the figures, every log and metrics.json.")
    p.add_argument("--observers", default="all", help="all or a comma-separated list")
    p.add_argument("--controllers", default="backstepping",
                   help="all or a comma-separated list of " + ", ".join(CONTROLLERS) + " (CTRL_TYPE, "
                        "set before arming; default backstepping): each flown with each observer; "
                        "indi takes none (--observers none); a baseline's flights are labelled "
                        "<controller> or <controller>+<observer> (docs/baselines.md)")
    p.add_argument("--scenarios", default="all", help="all or a comma-separated list")
    p.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per combination (default 1)")
    p.add_argument("--jobs", type=int, default=1, help="flights at once (default 1)")
    p.add_argument("--speed", default="max", help="simulation speed (default max)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--json", action="store_true", help="print the list of metrics as the last line")

    p = sub.add_parser("campaign", help="fly a robustness campaign (SPEC.yaml) on Dask and report",
                       description="Fly every task of a campaign SPEC (docs/campaigns.md) through "
                                   "spawned SITLs on a Dask cluster; write DIR/results.parquet, "
                                   "results.csv, report.md and figures. Rerunning skips the "
                                   "flights already in DIR.")
    p.add_argument("spec", help="the campaign's SPEC YAML (e.g. configs/campaigns/smoke.yaml)")
    p.add_argument("--out", required=True, help="output directory (an existing one is resumed)")
    p.add_argument("--scheduler", default="local",
                   help="'local' (a LocalCluster on this machine, the default) or the address of "
                        "a running 'dask scheduler', e.g. tcp://10.0.0.5:8786")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per "
                                               "core)")
    p.add_argument("--dry-run", action="store_true",
                   help="print the task count and a wall-time estimate (for a SPEC with "
                        "sequential: the fewest and the most flights); fly nothing")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--report-only", action="store_true",
                   help="fly nothing: write the table and report of the flights already in DIR "
                        "(an interrupted campaign's results so far)")
    p.add_argument("--seeds", type=int, metavar="N",
                   help="fly seeds 0..N-1 instead of the SPEC's seeds (a smaller run of the same "
                        "design; a later run with more seeds into the same DIR flies only the new "
                        "ones)")
    p.add_argument("--retry-failed", action="store_true",
                   help="fly again the flights of DIR whose row says failed (an error around the "
                        "flight, not its result: a SITL that did not start, a lockstep broken on "
                        "an overloaded machine); their new rows replace them. Without it a rerun "
                        "keeps every row")
    p.add_argument("--reuse", action="append", default=[], metavar="DIR",
                   help="a campaign folder whose rows of identical flights (the same flight_id) "
                        "are copied instead of flown (repeatable; after the SPEC's reuse key; a "
                        "bare name is a folder beside --out)")
    p = sub.add_parser("keygen", help="write a new MAVLink signing key to FILE (mode 0600)",
                       description="Write a MAVLink 2 signing key: one line of 64 hexadecimal "
                                   "digits (the 32-byte secret), readable by its owner only, for "
                                   "'autopilot --signing-key FILE' and 'gcs ... --signing-key "
                                   "FILE' (docs/security.md).")
    p.add_argument("file")
    p.add_argument("--force", action="store_true", help="replace an existing FILE")
    p.add_argument("--passphrase", action="store_true",
                   help="derive the key from a passphrase read from standard input, as "
                        "MAVProxy's 'signing key PASSPHRASE' does (SHA-256 of it), instead of "
                        "drawing a random one")
    _analyze_parser(sub)
    return parser


_PREDICT_DESCRIPTION = """\
Frequency responses of the closed loop about hover at 1 m, for each controller, computed from
the objects that fly: one step of the autopilot's FlightController (its discretised observer,
the backstepping gains of its parameter table, its allocation and rotor model) and of the
simulator's plant at 1 ms, linearised by central differences into a discrete state space
(docs/frequency.md). Discrete-time throughout, up to the Nyquist frequency (500 Hz).

Per axis: d_to_angle (disturbance torque to angle, rad/(N m)), d_to_dhat (to the estimate),
noise_to_rotor and rate_noise_to_rotor (angle or rate measurement noise to rotor 1's command),
d_to_rotor, r_to_angle (attitude reference to angle), r_to_rotor, r_to_dhat and loop (broken at
the plant input), with gain, phase and disk margins, M_s, the crossover and the bandwidths. Magnitudes in
dB of SI units, phases in degrees of the output relative to the input.

Prints the margins table and the bandwidth table (Markdown; docs/frequency.md holds them).

With --position: the position loop instead (position mode, hover at 1 m, eqs 24 to 26 with the
command filter and the attitude loop inside), broken where the thrust's horizontal force meets
the double integrator of eq. (1), for each attitude observer with the force observer off and on
(FOBS_ENABLE, issue 23): gain, phase and disk margins, M_s, the crossover, the delay margin and
the steady position offset per unit acceleration disturbance (docs/design.md, "The force
observer").

With --sensing imu: the imu rung's rotor noise at hover instead, per observer with
backstepping: the rotor commands' high-frequency RMS (rad/s) that gcs fly's actuator_hf_rms
measures (100 Hz log, zero-phase 5 Hz high-pass, four rotors), predicted from the sensors' noise
figures (configs/vehicle/crazyflie2.yaml: gyro white noise and quantisation, accelerometer
noise, motion capture position and attitude noise). The loop is the real plant, the simulator's
sensor models and their on-chip filters, the autopilot's estimator (--estimator; its 80 Hz gyro
low-pass) and flight controller, linearised at hover by perturbing one noise sample at each
phase of the estimator's 10 ms period. Prints the total and each input's share; "unstable" when
the linearised loop does not settle (its hover is then a limit cycle). About 15 s an observer
(docs/sensing.md, "Frequency terms")."""

_IDENTIFY_DESCRIPTION = """\
Estimate the frequency responses from chirp flights and compare them with the prediction:
Welch's H1 = P_xy / P_xx (scipy.signal.csd, welch) with the coherence (scipy.signal.coherence),
compared where the coherence exceeds 0.9 (tolerance 1 dB, 5 degrees). A log must carry the
input and the response at 1 kHz: fly a scenario with log_rate_hz: 1000, e.g.

  gcs fly chirp-roll-disturbance --spawn --observer cdobc --log dist-cdobc.mcap
  gcs fly chirp-roll-reference --spawn --observer cdobc --log ref-cdobc.mcap

A log with a disturbance on the axis gives d_to_angle, d_to_dhat and d_to_rotor; one with a
reference sweep gives r_to_angle. Prints a table of the agreements: against the prediction,
and against the prediction seen through the same estimator (the predicted loop driven by the
logged input and identified alike), which separates the vehicle's departure from the linear
model from the estimator's own error."""


def _analyze_parser(sub) -> None:
    p = sub.add_parser("analyze", help="frequency responses: predicted from the designs that fly, "
                                       "identified from chirp flights")
    asub = p.add_subparsers(dest="action", required=True)
    pr = asub.add_parser("predict", help="linearise every controller about hover; margins, Bode",
                         description=_PREDICT_DESCRIPTION,
                         formatter_class=argparse.RawDescriptionHelpFormatter,
                         epilog="Example: gcs analyze predict --observers all --axis all "
                                "--out docs/frequency")
    pr.add_argument("--observers", default="all",
                    help="all (default) or a comma-separated list: none, cdobc, oebdobc, eidbc, "
                         "tddobc, udebc")
    pr.add_argument("--controllers", default="backstepping",
                    help="backstepping (default), se3, mellinger, pid, indi, a comma-separated "
                         "list, or all: each with each observer, rows labelled <observer> for "
                         "backstepping, <controller> or <controller>+<observer> otherwise; "
                         "mellinger's and pid's loops are linearised over their attitude "
                         "updates' 2 ms (responses up to 250 Hz; docs/baselines.md)")
    pr.add_argument("--steps", type=float, metavar="SECONDS",
                    help="also the closed loop's responses to a unit attitude-reference step "
                         "and a unit disturbance-torque step over SECONDS (a table of their "
                         "peaks and settling; the samples in the JSON as steps)")
    pr.add_argument("--axis", default="roll",
                    help="roll (default), pitch, yaw, a comma-separated list, or all; with more "
                         "than one the JSON is keyed by observer, then axis")
    pr.add_argument("--freqs", metavar="F1,F2,...",
                    help="evaluate at these frequencies (Hz, 0 to 500) instead of the default "
                         "grid (0.01 Hz to 500 Hz, 60 per decade)")
    pr.add_argument("--out", metavar="DIR",
                    help="write the Bode figures DIR/predicted/<transfer>_<axis>.png (one "
                         "line per observer) and the tables DIR/margins.md")
    pr.add_argument("--position", action="store_true",
                    help="the position loop's margins with and without the force observer "
                         "(axes x, y; --axis, --freqs and --steps do not apply) instead of the "
                         "attitude loop's; with --out the table goes to DIR/position_margins.md")
    pr.add_argument("--sensing", choices=("paper", "imu"), default="paper",
                    help="paper (default): the transfers and margins above; imu: the rotor "
                         "high-frequency RMS at hover predicted from the imu rung's sensor noise "
                         "(backstepping; --axis, --freqs, --controllers, --position and --steps "
                         "do not apply; with --out the table goes to DIR/imu_rotor_hf.md; JSON: "
                         "{OBSERVER: {total, inputs: {INPUT: rad/s}, unsettled[, flown, "
                         "flown_window_s]}})")
    pr.add_argument("--estimator", choices=("ekf", "complementary"), default="ekf",
                    help="with --sensing imu: the autopilot's estimator (EST_TYPE; default ekf)")
    pr.add_argument("--flown", nargs="+", default=(), metavar="LOG.mcap",
                    help="with --sensing imu: gcs fly logs of hovers (configs/scenarios/"
                         "hover-imu.yaml, one per observer, flown with --estimator's estimator); "
                         "the table adds each one's actuator_hf_rms over its hold (from 1 s "
                         "after the position reference stops moving) and predicted / flown")
    pr.add_argument("--json", action="store_true",
                    help="print one JSON object as the last line: {OBSERVER: {TRANSFER: "
                         "{freq_hz, mag_db, phase_deg}, margins: {...}, bandwidths: {...}}} "
                         "(non-finite numbers as null)")
    ident = asub.add_parser("identify", help="Welch H1 estimates from chirp flight logs",
                            description=_IDENTIFY_DESCRIPTION,
                            formatter_class=argparse.RawDescriptionHelpFormatter,
                            epilog="Example: gcs analyze identify dist-*.mcap ref-*.mcap "
                                   "--axis roll --out docs/frequency/identified")
    ident.add_argument("logs", nargs="+", metavar="LOG.mcap", help="gcs fly logs of chirp flights")
    ident.add_argument("--axis", default="roll", choices=("roll", "pitch", "yaw"),
                       help="the axis swept (default roll)")
    ident.add_argument("--window", metavar="T0,T1",
                       help="the sweep's simulation-time window, s (default: where the input "
                            "moves, in attitude mode; the record analysed reaches half a Welch "
                            "segment beyond it, padded where the log has no more)")
    ident.add_argument("--out", metavar="DIR",
                       help="write DIR/<transfer>_<axis>.png: predicted lines, identified "
                            "markers, coherence beneath")
    ident.add_argument("--json", action="store_true",
                       help="print one JSON object as the last line: {OBSERVER: {TRANSFER: "
                            "{freq_hz, mag_db, phase_deg, coherence, reference_mag_db, "
                            "reference_phase_deg (the prediction averaged over each band as "
                            "the estimate is), agreement, ...}}}")


def _signing_key(args) -> bytes | None:
    """The key of ``--signing-key``, or None; a bad key file is a one-line CliError."""
    if not getattr(args, "signing_key", None):
        return None
    from dobc_sitl_shared.signing import KeyFileError, read_key
    try:
        return read_key(args.signing_key)
    except KeyFileError as exc:
        raise CliError(str(exc)) from None


def _connect(args, recorder=None):
    from .link import GcsLink, autopilot_link_of, connect_url
    url = connect_url(args.connect, args.instance)
    link = GcsLink(url, recorder=recorder, autopilot_link=autopilot_link_of(url, args.instance),
                   signing_key=_signing_key(args), retries=args.retries)
    link.wait_heartbeat(args.timeout)
    return link


def _cmd_params(args) -> int:
    link = _connect(args)
    if args.action == "list":
        for name, value in sorted(link.params_list().items()):
            print(f"{name:16s} {value:g}")
    elif args.action == "get":
        print(f"{args.name} {link.param_get(args.name):g}")
    else:
        print(f"{args.name} {link.param_set(args.name, args.value):g}")
    return 0


def _cmd_simple(args) -> int:
    link = _connect(args)
    if args.command == "arm":
        link.arm(args.force)
    elif args.command == "disarm":
        link.disarm(args.force)
    elif args.command == "land":
        link.set_mode(*MODES["LAND"])
    elif args.command == "mode":
        link.set_mode(*MODES[args.name])
    elif args.command == "takeoff":
        from pymavlink.dialects.v20 import common as mavlink
        link.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"),
                     float("nan"), args.alt)
    print(f"{args.command}: accepted")
    return 0


def _cmd_mission(args) -> int:
    from .mission_files import Mission, item_from_message, item_to_message, read_mission, write_mission
    link = _connect(args)
    if args.action == "upload":
        mission = read_mission(args.file)
        link.mission_upload([item_to_message(item) for item in mission.items])
        print(f"uploaded {len(mission.items)} items from {args.file}")
    elif args.action == "download":
        items = [item_from_message(m) for m in link.mission_download()]
        mission = Mission(items=items)
        if args.file:
            write_mission(mission, args.file)
            print(f"saved {len(items)} items to {args.file}")
        else:
            for item in items:
                print(f"{item.seq:3d} cmd {item.command:4d} frame {item.frame} "
                      f"p1 {item.param1:g} p2 {item.param2:g} x {item.x:.7f} y {item.y:.7f} z {item.z:g}")
    else:
        link.mission_clear()
        print("mission cleared")
    return 0


def _print_summary(metrics: dict, stream=sys.stdout) -> None:
    def fmt(v, unit=""):
        return "n/a" if v is None else f"{v:.4g}{unit}"
    att = metrics.get("rms_attitude_error_deg") or {}
    pos = metrics.get("rms_position_error_m") or {}
    est = metrics.get("disturbance_estimate_rms_error") or {}
    print(f"{metrics['scenario']} with {metrics['observer']} (seed {metrics['seed']}): "
          f"{'completed' if metrics['completed'] else 'NOT completed'}"
          f"{' (' + metrics['reason'] + ')' if metrics.get('reason') else ''} in "
          f"{fmt(metrics.get('sim_time_s'), ' s')} simulated, {fmt(metrics.get('wall_time_s'), ' s')} wall",
          file=stream)
    print(f"  rms attitude error   roll {fmt(att.get('roll'))}  pitch {fmt(att.get('pitch'))}  "
          f"yaw {fmt(att.get('yaw'))} deg", file=stream)
    print(f"  rms position error   x {fmt(pos.get('x'))}  y {fmt(pos.get('y'))}  z {fmt(pos.get('z'))}"
          f"  norm {fmt(pos.get('norm'))} m   max {fmt(metrics.get('max_position_error_m'), ' m')}",
          file=stream)
    print(f"  disturbance estimate rms error  roll {fmt(est.get('roll'))}  pitch {fmt(est.get('pitch'))}"
          f"  yaw {fmt(est.get('yaw'))} N m", file=stream)
    print(f"  actuator high-frequency rms  {fmt(metrics.get('actuator_hf_rms'), ' rad/s')}",
          file=stream)
    state = metrics.get("estimation_error")
    if state:       # the imu rung's estimate against the truth
        print(f"  state estimate rms error  attitude {fmt(state['attitude_rms_deg'])} deg  rates "
              f"{fmt(state['rate_rms_deg_s'])} deg/s  position {fmt(state['position_rms_m'])} m",
              file=stream)
    iae_pos = metrics.get("iae_position_m_s") or {}
    iae_att = metrics.get("iae_attitude_deg_s") or {}
    print(f"  iae position  norm {fmt(iae_pos.get('norm'))}  z {fmt(iae_pos.get('z'))} m s   "
          f"iae attitude  roll {fmt(iae_att.get('roll'))}  pitch {fmt(iae_att.get('pitch'))} deg s",
          file=stream)
    print(f"  control effort {fmt(metrics.get('control_effort_rad2_s'), ' rad^2/s')}   peak tilt "
          f"{fmt(metrics.get('peak_tilt_deg'), ' deg')}   gust peak "
          f"{fmt(metrics.get('gust_peak_deviation_m'), ' m')}, recovery "
          f"{fmt(metrics.get('gust_recovery_time_s'), ' s')}", file=stream)
    print(f"  landing  last 0.15 m in {fmt(metrics.get('landing_final_descent_s'), ' s')}, "
          f"touchdown at {fmt(metrics.get('landing_touchdown_speed_m_s'), ' m/s')}, rebound "
          f"{fmt(metrics.get('landing_rebound_m'), ' m')}", file=stream)
    by_reason: dict[str, list[str]] = {}
    for metric, why in (metrics.get("missing") or {}).items():
        by_reason.setdefault(why, []).append(metric)
    for why, names in by_reason.items():
        print(f"  n/a {', '.join(names)}: {why}", file=stream)


def _cmd_keygen(args) -> int:
    from dobc_sitl_shared.signing import KeyFileError, key_from_passphrase, new_key, write_key
    if args.passphrase:
        if sys.stdin.isatty():
            import getpass
            phrase = getpass.getpass("passphrase: ")
        else:
            phrase = sys.stdin.readline().rstrip("\r\n")
        if not phrase:
            raise CliError("empty passphrase")
        try:
            key = key_from_passphrase(phrase)
        except UnicodeEncodeError:
            raise CliError("the passphrase must be ASCII (MAVProxy hashes its ASCII bytes)") \
                from None
    else:
        key = new_key()
    try:
        write_key(args.file, key, force=args.force)
    except KeyFileError as exc:
        raise CliError(str(exc)) from None
    print(f"wrote a signing key to {args.file} (mode 0600)")
    return 0


def _cmd_fly(args) -> int:
    if args.controller_config is not None and not args.spawn:
        raise CliError("--controller-config sets the gains of a spawned autopilot: add --spawn "
                       "(a running autopilot was started with its own, 'autopilot "
                       "--controller-config PATH')")
    from .run_flight import fly_once
    observer = args.observer or ("cdobc" if args.controller in (None, "backstepping") else "none")
    params = {}
    if args.estimator is not None:
        params["EST_TYPE"] = ESTIMATORS.index(args.estimator)
    if args.controller is not None:
        params[CTRL_TYPE] = CONTROLLERS.index(args.controller)
    if args.force_observer:
        params["FOBS_ENABLE"] = 1
    log_path = args.log
    if log_path is None:
        fd, log_path = tempfile.mkstemp(suffix=".mcap", prefix="gcs-fly-")
        os.close(fd)
    try:
        metrics = fly_once(args.scenario, observer, args.seed, args.speed, log_path,
                           spawn=args.spawn, connect=args.connect,
                           instance=None if args.spawn else args.instance,
                           quiet=args.quiet, timeout=args.timeout,
                           signing_key=_signing_key(args), signing_key_file=args.signing_key,
                           retries=args.retries, live=_live_server(args),
                           params=params or None, controller_config=args.controller_config)
    finally:
        if args.log is None:      # never named, so never kept: a flight that raised included
            os.remove(log_path)
    _print_summary(metrics, sys.stderr if args.json else sys.stdout)
    if args.log is None:
        metrics["log"] = None
    else:
        print(f"log: {log_path}", file=sys.stderr if args.json else sys.stdout)
    if args.json:
        print(strict_json.dumps(metrics, what="--json"))
    return 0 if metrics["completed"] else 1


def _live_server(args):
    """The live server of ``--live``, started before the flight (a port in use is refused before
    anything is spawned), stopped at exit; None without ``--live``."""
    if args.live is None:
        return None
    import atexit

    from .live import LiveServer, parse_address
    server = LiveServer(*parse_address(args.live), rate_hz=args.live_rate)
    atexit.register(server.close)
    return server


def _cmd_live(args) -> int:
    from .live import watch
    watch(lambda recorder: _connect(args, recorder), args.address, scenario=args.scenario,
          log_path=args.log, duration_s=args.duration, rate_hz=args.live_rate)
    return 0


def _logged_gust(meta: dict) -> float | None:
    """The first gust of the scenario a log names, where a scenario of that name loads."""
    from dobc_sitl_shared.config import ConfigError, load_scenario

    from .analysis.response import first_gust_s
    try:
        return first_gust_s(load_scenario(meta["scenario"]).wind) if "scenario" in meta else None
    except ConfigError:
        return None


def _cmd_log(args) -> int:
    if args.action == "record":
        from dobc_sitl_shared.recorder import Recorder, finish_on_signals
        recorder = Recorder(args.out)
        finish_on_signals(recorder)
        link = _connect(args, recorder)
        end = None if args.duration is None else time.monotonic() + args.duration
        print(f"recording to {args.out}; Ctrl-C stops", file=sys.stderr)
        try:
            while end is None or time.monotonic() < end:
                link.recv(0.1)
        except KeyboardInterrupt:
            pass
        recorder.finish()
        print(f"recorded {recorder.message_count} messages", file=sys.stderr)
        return 0
    if args.action == "metrics":
        from .analysis.metrics import flight_metrics
        from .logreader import read_log
        log = read_log(args.file)
        meta = log.metadata.get("flight", {})
        seed = meta.get("seed")
        # The observer the autopilot reported flying, where the log has it; else the one asked.
        flown = log.metadata.get("autopilot", {}).get("observer", meta.get("observer", "?"))
        gust = args.gust_start if args.gust_start is not None else _logged_gust(meta)
        metrics = flight_metrics(log.tables_for("gcs" if "gcs" in log.tables else None),
                                 scenario=meta.get("scenario", "?"), observer=flown,
                                 seed=int(seed) if seed not in (None, "") else None, completed=True,
                                 gust_start_s=gust)
        # The controller the autopilot reported, where the log has it (logs since issue 25's).
        controller = log.metadata.get("autopilot", {}).get("controller")
        if controller is not None:
            from .run_flight import _with_controller
            metrics = _with_controller(metrics, controller)
        if args.json:
            print(strict_json.dumps(metrics, what="--json"))
        else:
            _print_summary(metrics)
        return 0
    if args.action == "plot":
        from .analysis.plots import plot_all
        from .logreader import read_log
        log = read_log(args.file)
        label = log.metadata.get("flight", {}).get("observer", os.path.basename(args.file))
        paths = plot_all({label: log.tables_for("gcs" if "gcs" in log.tables else None)},
                             args.out)
        for path in paths:
            print(path)
        return 0
    from .export import export_csv, export_tlog
    if args.to == "tlog":
        out = args.out or os.path.splitext(args.file)[0] + ".tlog"
        export_tlog(args.file, out)
    else:
        out = args.out or os.path.splitext(args.file)[0] + "-csv"
        export_csv(args.file, out)
    print(out)
    return 0


def _cmd_compare(args) -> int:
    from .compare import run_comparison
    metrics = run_comparison(args.observers, args.scenarios, args.seeds, args.jobs, args.speed,
                             args.out, controllers=args.controllers)
    print(f"report: {os.path.join(args.out, 'report.md')}")
    if args.json:
        print(strict_json.dumps(metrics, what="--json"))
    return 0


def _cmd_campaign(args) -> int:
    if args.workers is not None and args.workers < 1:
        raise CliError("--workers must be at least 1")
    from .campaign import run_campaign
    from .campaign.spec import load_spec
    spec = load_spec(args.spec)
    if args.seeds is not None:
        if args.seeds < 1:
            raise CliError("--seeds must be at least 1")
        spec = dataclasses.replace(spec, seeds=tuple(range(args.seeds)))
    frame = run_campaign(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                         dry_run=args.dry_run, quiet=args.quiet, fly=not args.report_only,
                         reuse=args.reuse, retry_failed=args.retry_failed)
    if frame is not None:
        failed = int(frame["failed"].fillna(False).astype(bool).sum())
        print(f"{len(frame)} flights ({failed} failed); results: "
              f"{os.path.join(args.out, 'results.parquet')}, report: "
              f"{os.path.join(args.out, 'report.md')}")
    return 0


def _cmd_analyze(args) -> int:
    from . import analyze
    if args.action == "predict" and args.sensing == "imu":
        if (args.position or args.freqs is not None or args.axis != "roll"
                or args.controllers != "backstepping" or args.steps is not None):
            raise CliError("--sensing imu predicts backstepping's rotor noise summed over the "
                           "three axes, as actuator_hf_rms measures it; --position, --freqs, "
                           "--axis, --controllers and --steps do not apply to it")
        result, tables = analyze.run_predict_imu(analyze.parse_observers(args.observers),
                                                 args.estimator, args.out, args.flown)
        print(tables)
    elif args.action == "predict" and (args.estimator != "ekf" or args.flown):
        raise CliError("--estimator and --flown apply to --sensing imu only")
    elif args.action == "predict" and args.position:
        if args.freqs is not None or args.axis != "roll" or args.steps is not None:
            raise CliError("--position gives the x and y axes of the position loop's margins; "
                           "--axis and --freqs do not apply to it, nor does --steps")
        if args.controllers != "backstepping":
            raise CliError("--position gives the margins of the paper's position loop "
                           "(backstepping's, with and without the force observer); --controllers "
                           "does not apply to it")
        result, tables = analyze.run_predict_position(analyze.parse_observers(args.observers),
                                                      args.out)
        print(tables)
    elif args.action == "predict":
        result, tables = analyze.run_predict(analyze.parse_observers(args.observers),
                                             analyze.parse_axes(args.axis),
                                             analyze.parse_freqs(args.freqs), args.out,
                                             analyze.parse_controllers(args.controllers),
                                             args.steps)
        print(tables)
    else:
        window = None
        if args.window:
            try:
                window = tuple(float(v) for v in args.window.split(","))
            except ValueError:
                window = ()
            if len(window) != 2 or window[1] <= window[0]:
                raise CliError("--window takes T0,T1 in seconds of simulation time, T0 < T1")
        result, tables = analyze.run_identify(args.logs, args.axis, args.out, window)
        print(tables)
    if args.json:
        print(json.dumps(result))
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from dobc_sitl_shared.config import ConfigError

    from .link import LinkError
    handlers = {"params": _cmd_params, "arm": _cmd_simple, "disarm": _cmd_simple,
                "land": _cmd_simple, "mode": _cmd_simple, "takeoff": _cmd_simple,
                "mission": _cmd_mission, "fly": _cmd_fly, "log": _cmd_log,
                "compare": _cmd_compare, "campaign": _cmd_campaign, "analyze": _cmd_analyze,
                "keygen": _cmd_keygen, "live": _cmd_live}
    try:
        return handlers[args.command](args)
    except (LinkError, ConfigError, CliError, OSError, ValueError, RuntimeError) as exc:
        print(f"gcs: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("gcs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
