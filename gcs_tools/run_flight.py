"""One flight of a scenario, end to end: spawn a SITL (or connect to one), record the MAVLink
streams to MCAP, fly the scripted mission (``fly.py``), and compute its metrics from the log.

What ``gcs fly`` runs, and every flight of ``gcs compare``; ``cli.py`` only parses arguments.
"""
from __future__ import annotations

import sys
import time

from dobc_sitl_shared.config import load_scenario
from dobc_sitl_shared.recorder import Recorder

from .analysis.metrics import MESSAGES, flight_metrics
from .analysis.response import first_gust_s
from .fly import fly_scenario
from .link import GcsLink, LinkError, autopilot_link_of, connect_url
from .logreader import read_log
from .spawn import Sitl

__all__ = ["fly_once", "flight_reason", "metrics_window"]


def metrics_window(scenario, result) -> tuple[float, float] | None:
    """The simulation-time window the paper's figures show: the scenario's reference phase.

    Attitude: from the end of the climb to the end of the manoeuvres (its horizontal position is
    not controlled, so the landing that follows says nothing about the observers). Trajectory: the
    140 s of eqs (27)-(29). Way-point: from arming to the end of the mission, which ends with the
    vehicle disarmed on the ground: None, the metrics' own armed span (exact in simulation time,
    where the moment this program noticed the disarming is not).
    """
    t0 = result.t0_sim_s
    if scenario.kind == "attitude":
        return (t0 + float(scenario.reference["climb_s"]), t0 + scenario.duration_s)
    if scenario.kind == "trajectory":
        return (t0, t0 + scenario.duration_s)
    return None


def flight_reason(reason: str, metrics: dict) -> str:
    """Why a flight did not complete: the ground station's ``reason``, or else the breaches of the
    metrics' sanity envelope (``completed`` is false for either, ``docs/metrics.md``); '' for a
    completed flight.

    >>> flight_reason("", {"completed": False,
    ...                    "envelope_violations": ["position error 5.77 m is beyond 5.0 m"]})
    'outside the envelope: position error 5.77 m is beyond 5.0 m'
    >>> flight_reason("", {"completed": True, "envelope_violations": []})
    ''
    """
    if reason:
        return reason
    violations = metrics.get("envelope_violations") or []
    if not metrics.get("completed") and violations:
        return "outside the envelope: " + "; ".join(violations)
    return ""


_told_no_scene = False


def _add_scene(recorder, scenario) -> None:
    """The 3D view and the figures' signals in the log, where foxglove-sdk (the live extra) is
    installed; without it the log has the MAVLink channels only, and stderr says so once."""
    global _told_no_scene
    try:
        from .scene3d import FlightScene
    except ImportError as exc:
        if not _told_no_scene:
            _told_no_scene = True
            print(f"gcs: the log has no 3D view ({exc}): pip install -e '.[live]'",
                  file=sys.stderr)
        return
    recorder.taps.append(FlightScene(recorder, scenario))


def _with_controller(metrics: dict, controller: str) -> dict:
    """``metrics`` with ``controller`` (the one flown, as the autopilot reported it) next to the
    ``observer``, where ``docs/results/metrics.json`` has it."""
    items = list(metrics.items())
    at = [k for k, _ in items].index("observer") + 1
    return dict(items[:at] + [("controller", controller)] + items[at:])


def _first_heartbeat(link, sitl, timeout_s: float) -> None:
    """Wait for the spawned autopilot's first heartbeat, a second at a time, checking between
    that neither process has exited (a bad option or file: its error at once, not a timeout)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            link.wait_heartbeat(min(1.0, max(0.1, deadline - time.monotonic())))
            return
        except LinkError:
            sitl.check()
            if time.monotonic() >= deadline:
                # The whole wait, not the last slice's 'within 0 s'.
                signing = getattr(link, "signing", None)
                rejected = signing.reject_count if signing is not None else 0
                raise LinkError(f"no heartbeat from the spawned autopilot on {link.url} within "
                                f"{timeout_s:g} s, though it and the simulator are running"
                                + (f" ({rejected} messages rejected for their signature)"
                                   if rejected else "")) from None


def fly_once(scenario_name: str, observer: str, seed: int, speed: str, log_path: str,
             spawn: bool = True, connect: str | None = None, instance: int | None = None,
             quiet: bool = False, timeout: float = 10.0, params: dict | None = None,
             sim_args=(), autopilot_log: str | None = None, on_tables=None,
             signing_key: bytes | None = None, signing_key_file: str | None = None,
             retries: int | None = None, live=None,
             controller_config: str | None = None) -> dict:
    """Fly one scenario (spawning a SITL if asked) and return its metrics object.

    The metrics' ``observer`` and ``controller`` are the ones the autopilot reports it flies
    (``DOB_OBSERVER`` and ``CTRL_TYPE``, read over MAVLink before arming), not the ones asked
    for; a spawned SITL must also report the spawn's token as its AUTOPILOT_VERSION.uid, or
    the flight is refused.

    ``params``: autopilot parameters set over MAVLink before arming (``fly_scenario``).
    ``sim_args`` (more ``simulator`` options), ``autopilot_log`` (``autopilot --log``) and
    ``controller_config`` (``autopilot --controller-config``) apply to a spawned SITL only.
    ``on_tables``: called with the tables the metrics were computed from (the ground station's
    link, the message types of :data:`gcs_tools.analysis.metrics.MESSAGES`: the truth among
    them), so a caller that needs only those need not read the log again.

    The log also holds the flight in 3D and the figures' signals (``gcs_tools/scene3d.py``).
    ``live``: a :class:`gcs_tools.live.LiveServer` (started by the caller, so that a port in use
    is refused before a SITL is spawned) that serves the log's messages while it is written.
    """
    scenario = load_scenario(scenario_name)
    sitl = Sitl(scenario.path, observer, seed, speed, autopilot_log=autopilot_log,
                extra_sim_args=sim_args, signing_key_file=signing_key_file,
                controller_config=controller_config) if spawn else None
    try:
        meta = {"scenario": scenario.name, "observer": observer, "seed": str(seed),
                "speed": speed}
        with Recorder(log_path, metadata=meta) as recorder:
            _add_scene(recorder, scenario)
            if live is not None:
                live.attach(recorder)
                if not quiet:
                    print(f"live: {live.url} (Foxglove: Open connection, Foxglove WebSocket)",
                          file=sys.stderr)
            if sitl is not None:
                link = GcsLink(sitl.gcs_url, recorder=recorder, sock=sitl.gcs_socket,
                               signing_key=signing_key, retries=retries)
            else:
                url = connect_url(connect, instance or 0)
                link = GcsLink(url, recorder=recorder,
                               autopilot_link=autopilot_link_of(url, instance or 0),
                               signing_key=signing_key, retries=retries)
            try:
                if sitl is not None:
                    _first_heartbeat(link, sitl, max(timeout, 30.0))
                try:
                    result = fly_scenario(link, scenario, quiet=quiet,
                                          ready_timeout=max(timeout, 30.0),
                                          expect_uid=None if sitl is None else sitl.token,
                                          params=params)
                except LinkError:
                    if sitl is not None:
                        sitl.check()      # a spawned process that exited: say that, and why
                    raise
                recorder.add_metadata("autopilot", {"observer": result.observer,
                                                    "controller": result.controller,
                                                    "uid": result.uid})
            finally:
                link.close()
                if live is not None:
                    live.detach()
        log_error = recorder.error
    finally:
        if sitl is not None:
            sitl.stop()
    tables = read_log(log_path, names=MESSAGES).tables_for("gcs")   # what the metrics read
    if on_tables is not None:
        on_tables(tables)
    metrics = flight_metrics(tables, scenario=scenario.name, observer=result.observer, seed=seed,
                             completed=result.completed, wall_time_s=result.wall_time_s,
                             window_s=metrics_window(scenario, result),
                             gust_start_s=first_gust_s(scenario.wind))
    metrics = _with_controller(metrics, result.controller)
    metrics["sim_time_s"] = result.sim_time_s
    metrics["flight_wall_time_s"] = result.flight_wall_s
    reason = flight_reason(result.reason, metrics)
    if reason:
        metrics["reason"] = reason
    metrics["log"] = log_path
    if log_error is not None:
        metrics["log_error"] = log_error      # the metrics are of the part recorded
    return metrics
