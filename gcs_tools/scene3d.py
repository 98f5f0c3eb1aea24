"""The flight in 3D and the paper's figures as Foxglove messages, made from what the ground station
records and written into the same MCAP log (and, through the recorder's taps, served live by
``gcs_tools/live.py``), so one Foxglove layout (``docs/foxglove/``) opens a log and a live flight
alike.

Every message is stamped with the simulation time of the TRUTH sample it is made from (the
simulator's ground truth, ``dobc_sitl_shared/arrays.py``), as the MAVLink channels are:

========================  ==========================  ==============================================
topic                     schema                      what, how often (simulation time)
========================  ==========================  ==============================================
``/tf``                   ``foxglove.FrameTransform``  ``world`` (ENU, z up, origin at home) to
                                                       ``body`` (FLU): the true pose, every other
                                                       TRUTH (25 Hz)
``/scene/vehicle``        ``foxglove.SceneUpdate``     in ``body``: hub, two arms, the four rotors
                                                       (1 front-right, 2 rear-right, 3 rear-left,
                                                       4 front-left) as cylinders whose height is
                                                       the rotor's speed over ``omega_max``; with
                                                       the first pose 0.1 s after the last (0.12 s)
``/scene/flown``          ``foxglove.SceneUpdate``     in ``world``: the path flown, a point every
                                                       0.12 s, the whole line every 1 s
``/scene/reference``      ``foxglove.SceneUpdate``     in ``world``: the reference path (the spiral
                                                       of eqs 27-29, the way-point mission's legs,
                                                       the attitude flight's climb) and way-points;
                                                       at the first TRUTH and every 5 s
``/figures``              ``dobc.Figures`` (JSON)      the paper's figures' signals with each pose
                                                       (25 Hz; below)
========================  ==========================  ==============================================

The Foxglove messages are protobuf with the schemas of the ``foxglove-sdk`` package; what is
resent (the paths every 1 s and 5 s) is so that a viewer seeking in a log, or joining a live
flight late, gets the latest whole one (Foxglove shows the newest message of a topic before the
playback time).

``/figures`` puts each sample of the truth beside the newest reference and estimate before it, in
the paper's frames and units (ENU, FLU, degrees, N m, rad/s, m): the true attitude (TRUTH's Euler
angles) and the attitude reference (ATTITUDE_TARGET's quaternion, NED/FRD, turned into the
paper's ZYX Euler angles of FLU in ENU; null where ignored), the true disturbance and the
observer's estimate (DIST_EST), the true rotor speeds and the commanded ones
(ACTUATOR_OUTPUT_STATUS), the true position, the position reference (POSITION_TARGET_LOCAL_NED in
ENU) and their difference. Foxglove's plots cannot combine two topics (a difference, a
quaternion's Euler angles), so the figures' signals are made here, once. The newest reference
before a truth sample is what the vehicle was tracking then (each is held until the next); the
metrics (``gcs_tools/analysis/metrics.py``) interpolate instead, so these are for viewing, not
for numbers.

The vehicle is drawn ``DRAW_SCALE`` times its size: the Crazyflie's 9 cm would be a speck beside
the spiral's 30 m.
"""
from __future__ import annotations

import json
import math

from foxglove import messages as fg

from dobc_sitl_shared import frames
from dobc_sitl_shared.arrays import (
    DIST_EST,
    DIST_EST_NAME,
    TRUTH_DIST,
    TRUTH_EULER,
    TRUTH_NAME,
    TRUTH_OMEGA,
    TRUTH_POS_ENU,
)
from dobc_sitl_shared.config import VehicleParams, load_vehicle
from dobc_sitl_shared.recorder import TOPIC_PREFIX

from .references import spiral

__all__ = ["FlightScene", "reference_path", "channel_specs", "TOPICS", "DRAW_SCALE", "FIGURES_SCHEMA"]

WORLD, BODY = "world", "body"
TOPIC_TF, TOPIC_VEHICLE = "/tf", "/scene/vehicle"
TOPIC_FLOWN, TOPIC_REFERENCE, TOPIC_FIGURES = "/scene/flown", "/scene/reference", "/figures"
TOPICS = (TOPIC_TF, TOPIC_VEHICLE, TOPIC_FLOWN, TOPIC_REFERENCE, TOPIC_FIGURES)

DRAW_SCALE = 10.0
SAMPLE_PERIOD_NS = 39_000_000     # every other TRUTH (50 Hz): /tf and /figures at 25 Hz
VEHICLE_PERIOD_NS = 100_000_000
FLOWN_POINT_NS = 100_000_000
FLOWN_PERIOD_NS = 1_000_000_000
REFERENCE_PERIOD_NS = 5_000_000_000
SPIRAL_STEP_S = 0.25        # the reference line's points: 8 per metre at the spiral's top speed

_ROTOR_SIGNS = ((1, -1), (-1, -1), (-1, 1), (1, 1))   # (x, y) of rotors 1..4 in FLU, X frame
_ROTOR_HEIGHT_M = 0.03      # drawn height of a rotor at omega_max, before DRAW_SCALE
_ATTITUDE_IGNORE = 128      # ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
_POSITION_IGNORE_BITS = (1, 2, 4)   # POSITION_TARGET_TYPEMASK X, Y, Z ignore (NED order)
_MAV_FRAME_LOCAL_NED = 1

_AXES3 = {"type": "object", "properties": {k: {"type": ["number", "null"]} for k in "xyz"}}
_RPY = {"type": "object",
        "properties": {k: {"type": ["number", "null"]} for k in ("roll", "pitch", "yaw")}}
_ROTORS = {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 4, "maxItems": 4}
FIGURES_SCHEMA = {
    "title": "dobc.Figures",
    "description": "The paper's figures' signals at one TRUTH sample (gcs_tools/scene3d.py)",
    "type": "object",
    "properties": {
        "t_s": {"type": "number", "description": "simulation time, s"},
        "attitude_deg": _RPY | {"description": "true ZYX Euler angles of FLU in ENU, deg"},
        "attitude_reference_deg": _RPY | {"description": "ATTITUDE_TARGET in the same angles"},
        "disturbance_Nm": _RPY | {"description": "true matched disturbance torques, N m"},
        "disturbance_estimate_Nm": _RPY | {"description": "DIST_EST, N m"},
        "rotor_speed_rad_s": _ROTORS | {"description": "true rotor speeds 1..4, rad/s"},
        "rotor_command_rad_s": _ROTORS | {"description": "ACTUATOR_OUTPUT_STATUS 1..4, rad/s"},
        "position_m": _AXES3 | {"description": "true position, ENU, m"},
        "position_reference_m": _AXES3 | {"description": "POSITION_TARGET_LOCAL_NED in ENU, m"},
        "position_error_m": {"type": "object", "description": "true minus reference, m",
                             "properties": {k: {"type": ["number", "null"]}
                                            for k in ("x", "y", "z", "norm")}},
    },
}


def channel_specs() -> list[tuple[str, str, str, str, bytes]]:
    """``(topic, message encoding, schema name, schema encoding, schema)`` of each channel the
    scene writes, in the order it adds them (what a live view announces before they exist)."""
    specs = []
    for topic, cls in ((TOPIC_TF, fg.FrameTransform), (TOPIC_VEHICLE, fg.SceneUpdate),
                       (TOPIC_FLOWN, fg.SceneUpdate), (TOPIC_REFERENCE, fg.SceneUpdate)):
        schema = cls.get_schema()
        specs.append((topic, "protobuf", schema.name, schema.encoding, bytes(schema.data)))
    specs.append((TOPIC_FIGURES, "json", "dobc.Figures", "jsonschema",
                  json.dumps(FIGURES_SCHEMA).encode()))
    return specs


def reference_path(scenario) -> tuple[list[tuple[float, float, float]],
                                      list[tuple[float, float, float]]]:
    """``(path, waypoints)`` of a scenario's reference, ENU metres about home.

    >>> from dobc_sitl_shared.config import load_scenario
    >>> path, points = reference_path(load_scenario("short"))
    >>> path, points
    ([(0.0, 0.0, 0.0), (0.0, 0.0, 2.0), (1.0, 0.0, 2.0), (1.0, 0.0, 0.0)], [(1.0, 0.0, 2.0)])
    """
    ref = scenario.reference
    if scenario.kind == "trajectory":
        n = int(round(min(scenario.duration_s, 140.0) / SPIRAL_STEP_S))
        return [spiral(i * SPIRAL_STEP_S)[0] for i in range(n + 1)], []
    if scenario.kind == "attitude":
        top = (0.0, 0.0, float(ref["climb_alt_m"]))
        return [(0.0, 0.0, 0.0), top], [top]
    points = [tuple(float(v) for v in wp["enu_m"]) for wp in ref["waypoints"]]
    path = [(0.0, 0.0, 0.0), (0.0, 0.0, float(ref["takeoff_alt_m"]))] + points
    if ref.get("land", True):
        path.append((points[-1][0], points[-1][1], 0.0))
    return path, points


def _stamp(t_ns: int) -> fg.Timestamp:
    return fg.Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


def _color(r: float, g: float, b: float, a: float = 1.0) -> fg.Color:
    return fg.Color(r=r, g=g, b=b, a=a)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0,
          q: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)) -> fg.Pose:
    return fg.Pose(position=fg.Vector3(x=x, y=y, z=z),
                   orientation=fg.Quaternion(w=q[0], x=q[1], y=q[2], z=q[3]))


def _line(points, color: fg.Color, thickness_m: float) -> fg.LinePrimitive:
    return fg.LinePrimitive(type=fg.LinePrimitiveLineType.LineStrip, pose=_pose(),
                            thickness=thickness_m, scale_invariant=False,
                            points=[fg.Point3(x=p[0], y=p[1], z=p[2]) for p in points],
                            color=color)


_TRUTH_USED = max(s.stop for s in (TRUTH_DIST, TRUTH_OMEGA, TRUTH_POS_ENU, TRUTH_EULER))
_DATA_KEY = b'"data":['


def _array_tokens(record: bytes, n: int, key: bytes = _DATA_KEY) -> list[str]:
    """The first ``n`` values of a record's array field (``data`` of a DEBUG_FLOAT_ARRAY unless
    ``key`` names another) as the record writes them (JSON numbers, null for NaN), without
    parsing the whole record.

    >>> _array_tokens(b'{"time_usec":1,"name":"TRUTH","array_id":1,"data":[0.5,null,2.0,3.0]}', 2)
    ['0.5', 'null']
    """
    start = record.index(key) + len(key)
    return record[start:].decode("ascii").split(",", n)[:n]


def _array_head(record: bytes, n: int) -> list[float | None]:
    """:func:`_array_tokens` as numbers, None for null: a third of the cost of json.loads.

    >>> _array_head(b'{"time_usec":1,"name":"TRUTH","array_id":1,"data":[0.5,null,2.0,3.0]}', 2)
    [0.5, None]
    """
    return [None if v == "null" else float(v) for v in _array_tokens(record, n)]


class _Parsed:
    """The newest record of a channel, parsed once however often it is read."""

    __slots__ = ("raw", "value")

    def __init__(self):
        self.raw, self.value = None, None

    def get(self, raw: bytes | None, parse):
        if raw is not self.raw:
            self.raw, self.value = raw, None if raw is None else parse(raw)
        return self.value


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


def _attitude_reference(raw: bytes) -> str:
    """ATTITUDE_TARGET's attitude as the paper's Euler angles, deg, as /figures writes them (null
    where it is ignored)."""
    msg = json.loads(raw)
    if msg["type_mask"] & _ATTITUDE_IGNORE or None in msg["q"]:
        return _NULL_RPY
    euler = frames.quat_to_euler(*frames.quat_ned_frd_to_enu_flu(*msg["q"]))
    return _rpy([math.degrees(v) for v in euler])


def _estimate(raw: bytes) -> str:
    """DIST_EST's three torques as /figures writes them."""
    return "{{\"roll\":{},\"pitch\":{},\"yaw\":{}}}".format(
        *_array_tokens(raw, DIST_EST.stop)[DIST_EST])


_ACTUATOR_KEY = b'"actuator":['


def _rotor_commands(raw: bytes) -> str:
    """ACTUATOR_OUTPUT_STATUS's first four outputs (the rotor commands) as /figures writes them."""
    return "[" + ",".join(_array_tokens(raw, 4, _ACTUATOR_KEY)) + "]"


def _position_reference_text(raw: bytes) -> tuple[list[float | None], str]:
    """:func:`_position_reference`, and as /figures writes it."""
    ref = _position_reference(raw)
    return ref, _xyz(ref)


def _position_reference(raw: bytes) -> list[float | None]:
    """POSITION_TARGET_LOCAL_NED's position in ENU, None where ignored or not in LOCAL_NED."""
    msg = json.loads(raw)
    if msg["coordinate_frame"] != _MAV_FRAME_LOCAL_NED:
        return [None, None, None]
    ned = [None if msg["type_mask"] & bit else msg[k] for k, bit in zip("xyz", _POSITION_IGNORE_BITS)]
    return [ned[1], ned[0], None if ned[2] is None else -ned[2]]      # frames.ned_to_enu


class FlightScene:
    """Writes the 3D scene and the figures' signals into ``recorder`` as the flight's TRUTH,
    references and estimates are recorded (a tap: ``recorder.taps.append(scene)``).

    Parameters
    ----------
    recorder : dobc_sitl_shared.recorder.Recorder
        The flight's recorder; its channels are added at once.
    scenario : dobc_sitl_shared.config.Scenario, optional
        For the reference path and way-points (none drawn without it).
    vehicle : VehicleParams, optional
        For the rotors' positions and scale (default: the paper's Crazyflie).
    """

    def __init__(self, recorder, scenario=None, vehicle: VehicleParams | None = None):
        self.recorder = recorder
        vehicle = vehicle or load_vehicle()
        # The paper's mixer (eqs 5, 6) puts each rotor l/sqrt(2) from the body's x and y axes, so
        # l from its centre (configs/vehicle/crazyflie2.yaml).
        self._arm_xy_m = vehicle.l / math.sqrt(2.0)
        self._rotor_diameter_m = 2.0 * (vehicle.r_rotor or 0.023)
        self._omega_max = vehicle.omega_max
        self._path, self._waypoints = reference_path(scenario) if scenario is not None else ([], [])
        ids = {spec[0]: recorder.add_channel(*spec) for spec in channel_specs()}
        self._tf, self._vehicle = ids[TOPIC_TF], ids[TOPIC_VEHICLE]
        self._flown, self._reference = ids[TOPIC_FLOWN], ids[TOPIC_REFERENCE]
        self._figures = ids[TOPIC_FIGURES]
        self._own = set(ids.values())
        self._kinds: dict[int, str | None] = {}   # MAVLink channel id -> what it is to us
        self._latest: dict[str, bytes] = {}       # newest record of each reference / estimate
        self._parsed = {k: _Parsed() for k in ("ATTITUDE_TARGET", DIST_EST_NAME,
                                               "ACTUATOR_OUTPUT_STATUS",
                                               "POSITION_TARGET_LOCAL_NED")}
        self._flown_points: list[tuple[float, float, float]] = []
        self._next_sample = self._next_vehicle = self._next_point = 0
        self._next_flown = self._next_reference = 0

    def __call__(self, channel_id: int, log_time_ns: int, data: bytes) -> None:
        kind = self._kinds.get(channel_id, "?")
        if kind == "?":
            kind = self._kinds[channel_id] = self._kind(channel_id)
        if kind is None:
            return
        if kind == "DEBUG_FLOAT_ARRAY":
            head = data[:48]
            if b'"name":"' + TRUTH_NAME.encode() + b'"' in head:
                self._truth(log_time_ns, _array_tokens(data, _TRUTH_USED))
            elif b'"name":"' + DIST_EST_NAME.encode() + b'"' in head:
                self._latest[DIST_EST_NAME] = data
        else:
            self._latest[kind] = data

    def _kind(self, channel_id: int) -> str | None:
        if channel_id in self._own:
            return None
        topic = self.recorder.channels[channel_id].topic
        name = topic[len(TOPIC_PREFIX):] if topic.startswith(TOPIC_PREFIX) else None
        return name if name in ("DEBUG_FLOAT_ARRAY", "ATTITUDE_TARGET", "ACTUATOR_OUTPUT_STATUS",
                                "POSITION_TARGET_LOCAL_NED") else None

    # -- what each TRUTH sample gives ----------------------------------------------------------
    def _truth(self, t_ns: int, tokens: list[str]) -> None:
        # Every other sample: the scene doubled the ground station's recording cost at every one
        # (docs/performance.md, "Watching live"), and 25 Hz moves and plots smoothly.
        if t_ns < self._next_sample:
            return
        self._next_sample = t_ns + SAMPLE_PERIOD_NS
        x, y, z = (math.nan if v == "null" else float(v) for v in tokens[TRUTH_POS_ENU])
        roll, pitch, yaw = (math.nan if v == "null" else float(v) for v in tokens[TRUTH_EULER])
        q = frames.euler_to_quat(roll, pitch, yaw)
        write = self.recorder.write
        stamp = _stamp(t_ns)
        if all(math.isfinite(v) for v in (x, y, z, *q)):
            write(self._tf, t_ns, fg.FrameTransform(
                timestamp=stamp, parent_frame_id=WORLD, child_frame_id=BODY,
                translation=fg.Vector3(x=x, y=y, z=z),
                rotation=fg.Quaternion(w=q[0], x=q[1], y=q[2], z=q[3])).encode())
            if t_ns >= self._next_point:
                self._next_point = t_ns + FLOWN_POINT_NS
                self._flown_points.append((x, y, z))
        if t_ns >= self._next_reference:
            self._next_reference = t_ns + REFERENCE_PERIOD_NS
            write(self._reference, t_ns, self._reference_update(stamp))
        if t_ns >= self._next_vehicle:
            self._next_vehicle = t_ns + VEHICLE_PERIOD_NS
            omegas = [0.0 if v == "null" else float(v) for v in tokens[TRUTH_OMEGA]]
            write(self._vehicle, t_ns, self._vehicle_update(stamp, omegas))
        if t_ns >= self._next_flown and self._flown_points:
            self._next_flown = t_ns + FLOWN_PERIOD_NS
            write(self._flown, t_ns, fg.SceneUpdate(entities=[fg.SceneEntity(
                timestamp=stamp, frame_id=WORLD, id="flown",
                lines=[_line(self._flown_points, _color(0.1, 0.5, 1.0), 0.08)])]).encode())
        write(self._figures, t_ns, self._figures_record(t_ns, tokens, (x, y, z),
                                                        (roll, pitch, yaw)))

    def _vehicle_update(self, stamp, omegas) -> bytes:
        s, a = DRAW_SCALE, self._arm_xy_m
        arm_len = 2.0 * math.hypot(a, a) * s
        grey, dark = _color(0.6, 0.6, 0.65), _color(0.2, 0.2, 0.25)
        cubes = [fg.CubePrimitive(pose=_pose(), size=fg.Vector3(x=0.03 * s, y=0.03 * s,
                                                                 z=0.01 * s), color=dark)]
        for yaw in (math.pi / 4, -math.pi / 4):
            cubes.append(fg.CubePrimitive(pose=_pose(q=frames.euler_to_quat(0.0, 0.0, yaw)),
                                          size=fg.Vector3(x=arm_len, y=0.004 * s, z=0.004 * s),
                                          color=grey))
        cylinders = []
        for i, ((sx, sy), omega) in enumerate(zip(_ROTOR_SIGNS, omegas)):
            frac = max(0.0, min(1.0, (omega or 0.0) / self._omega_max))
            h = max(1e-3, _ROTOR_HEIGHT_M * frac) * s
            front = i in (0, 3)
            cylinders.append(fg.CylinderPrimitive(
                pose=_pose(sx * a * s, sy * a * s, 0.5 * h),
                size=fg.Vector3(x=self._rotor_diameter_m * s, y=self._rotor_diameter_m * s, z=h),
                bottom_scale=1.0, top_scale=1.0,
                color=_color(0.9, 0.25, 0.2, 0.8) if front else _color(0.3, 0.3, 0.9, 0.8)))
        return fg.SceneUpdate(entities=[fg.SceneEntity(
            timestamp=stamp, frame_id=BODY, id="vehicle", frame_locked=True, cubes=cubes,
            cylinders=cylinders)]).encode()

    def _reference_update(self, stamp) -> bytes:
        entities = []
        if self._path:
            entities.append(fg.SceneEntity(timestamp=stamp, frame_id=WORLD, id="reference",
                                           lines=[_line(self._path, _color(0.2, 0.8, 0.3), 0.05)]))
        if self._waypoints:
            entities.append(fg.SceneEntity(
                timestamp=stamp, frame_id=WORLD, id="waypoints",
                spheres=[fg.SpherePrimitive(pose=_pose(*p), size=fg.Vector3(x=0.3, y=0.3, z=0.3),
                                            color=_color(1.0, 0.8, 0.1, 0.9))
                         for p in self._waypoints]))
        return fg.SceneUpdate(entities=entities).encode()

    def _figures_record(self, t_ns: int, tokens: list[str], position, euler) -> bytes:
        # Formatted here rather than by json.dumps (the same text at a fraction of the cost): the
        # truth's numbers as the TRUTH record writes them, each reference's text made once.
        latest, parsed = self._latest, self._parsed
        att_ref = parsed["ATTITUDE_TARGET"].get(latest.get("ATTITUDE_TARGET"),
                                                _attitude_reference) or _NULL_RPY
        est = parsed[DIST_EST_NAME].get(latest.get(DIST_EST_NAME), _estimate) or _NULL_RPY
        command = parsed["ACTUATOR_OUTPUT_STATUS"].get(latest.get("ACTUATOR_OUTPUT_STATUS"),
                                                       _rotor_commands) or _NULL_ROTORS
        ref, ref_text = parsed["POSITION_TARGET_LOCAL_NED"].get(
            latest.get("POSITION_TARGET_LOCAL_NED"), _position_reference_text) \
            or ((None, None, None), _xyz((None, None, None)))
        error = [None if r is None or not math.isfinite(p) else p - r
                 for p, r in zip(position, ref)]
        norm = math.sqrt(sum(e * e for e in error)) if None not in error else None
        deg = 180.0 / math.pi
        d_roll, d_pitch, d_yaw = tokens[TRUTH_DIST]
        x, y, z = tokens[TRUTH_POS_ENU]
        return (f'{{"t_s":{_num(t_ns * 1e-9)},"attitude_deg":{_rpy([v * deg for v in euler])},'
                f'"attitude_reference_deg":{att_ref},'
                f'"disturbance_Nm":{{"roll":{d_roll},"pitch":{d_pitch},"yaw":{d_yaw}}},'
                f'"disturbance_estimate_Nm":{est},'
                f'"rotor_speed_rad_s":[{",".join(tokens[TRUTH_OMEGA])}],'
                f'"rotor_command_rad_s":{command},'
                f'"position_m":{{"x":{x},"y":{y},"z":{z}}},"position_reference_m":{ref_text},'
                f'"position_error_m":{_xyz(error)[:-1]},"norm":{_num(norm)}}}}}').encode()


def _num(v: float | None) -> str:
    """A number as JSON writes it (``repr``), null for None, NaN and infinities.

    >>> _num(0.1), _num(None), _num(float("nan")), _num(3)
    ('0.1', 'null', 'null', '3.0')
    """
    return "null" if v is None or not math.isfinite(v) else repr(float(v))


def _rpy(values) -> str:
    r, p, y = values
    return f'{{"roll":{_num(r)},"pitch":{_num(p)},"yaw":{_num(y)}}}'


def _xyz(values) -> str:
    x, y, z = values
    return f'{{"x":{_num(x)},"y":{_num(y)},"z":{_num(z)}}}'


_NULL_RPY = '{"roll":null,"pitch":null,"yaw":null}'
_NULL_ROTORS = "[null,null,null,null]"
