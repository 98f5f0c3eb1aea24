"""The failsafe parameters (PX4's names) and the actions a failsafe can take.

The commander owns the failsafes themselves (``commander.py``): the offboard stream loss, the
numerical-fault guard and the geofence breach; this module holds what they are configured by,
so a ground station sees and sets them like any other parameter, and the mapping from PX4's
action numbers to what this vehicle can fly. ``docs/reliability.md`` has the table.

Actions: ``hold`` (AUTO.LOITER where the vehicle is), ``return`` (AUTO.RTL), ``land``
(AUTO.LAND where it is), ``terminate`` (rotors to their minimum and disarm, in the air too),
``warn`` (a STATUSTEXT only), ``none``.
"""
from __future__ import annotations

from .parameters import ParamError, ParamSpec

__all__ = ["OF_LOSS_T", "OBL_ACT", "FAIL_ACT_T", "NAN_HOLD", "GF_MAX_VER", "GF_MAX_HOR",
           "GF_ACTION", "FAIL_NAN", "failsafe_specs", "inject_nan", "offboard_loss_action", "geofence_action",
           "check_offboard_loss_action"]

OF_LOSS_T = "COM_OF_LOSS_T"
OBL_ACT = "COM_OBL_RC_ACT"
FAIL_ACT_T = "COM_FAIL_ACT_T"
NAN_HOLD = "COM_NAN_HOLD"
FAIL_NAN = "SYS_FAIL_NAN"
GF_MAX_VER = "GF_MAX_VER_DIST"
GF_MAX_HOR = "GF_MAX_HOR_DIST"
GF_ACTION = "GF_ACTION"

# PX4's COM_OBL_RC_ACT: 0 Position mode, 1 Altitude mode, 2 Manual, 3 Return, 4 Land, 5 Hold,
# 6 Terminate, 7 Disarm. Position mode without sticks is a hold; altitude and manual mode need
# a pilot (there is no RC here) and are refused.
_OBL_ACTIONS = {0: "hold", 3: "return", 4: "land", 5: "hold", 6: "terminate", 7: "terminate"}
# PX4's GF_ACTION: 0 None, 1 Warning, 2 Hold mode, 3 Return mode, 4 Terminate, 5 Land mode.
_GF_ACTIONS = {0: "none", 1: "warn", 2: "hold", 3: "return", 4: "terminate", 5: "land"}


def failsafe_specs(settings: dict) -> list[ParamSpec]:
    """The failsafe parameters; ``COM_OF_LOSS_T``'s default is ``navigation.offboard_timeout_s``
    of ``configs/autopilot.yaml``."""
    return [
        ParamSpec(OF_LOSS_T, float(settings["offboard_timeout_s"]), 0.05, 60.0, "float",
                  "offboard setpoint stream lost after this long without a setpoint, s of wall "
                  "time (the link's liveness); the vehicle then holds", "PX4"),
        ParamSpec(OBL_ACT, 4, 0, 7, "int",
                  "action COM_FAIL_ACT_T after the offboard stream is lost: 0 or 5 hold, 3 return, "
                  "4 land, 6 terminate, 7 disarm (1, 2 need RC: refused)", "PX4 (default: design)"),
        ParamSpec(FAIL_ACT_T, 5.0, 0.0, 25.0, "float",
                  "hold this long (s of simulation time) between a failsafe's trigger and its "
                  "action", "PX4"),
        ParamSpec(NAN_HOLD, 10, 0, 1000, "int",
                  "control steps a non-finite state, estimate or command may last (the last good "
                  "command is held) before the rotors go to their minimum and the vehicle "
                  "disarms", "design"),
        ParamSpec(FAIL_NAN, 0, 0, 3, "int",
                  "failure injection, for tests: a NaN from the next step on in 1 the measured "
                  "attitude, 2 the observer's estimate, 3 the rotor commands; 0 off",
                  "design (PX4's SYS_FAILURE_EN family)"),
        ParamSpec(GF_MAX_VER, 0.0, 0.0, 10000.0, "float",
                  "geofence: maximum height above home, m (0: off)", "PX4"),
        ParamSpec(GF_MAX_HOR, 0.0, 0.0, 100000.0, "float",
                  "geofence: maximum horizontal distance from home, m (0: off)", "PX4"),
        ParamSpec(GF_ACTION, 2, 0, 5, "int",
                  "geofence breach action: 0 none, 1 warning, 2 hold, 3 return, 4 terminate, "
                  "5 land", "PX4"),
    ]


def check_offboard_loss_action(value: int) -> None:
    """Raise :class:`ParamError` for a ``COM_OBL_RC_ACT`` this vehicle cannot fly."""
    if value not in _OBL_ACTIONS:
        raise ParamError(f"{OBL_ACT}: {value} (altitude or manual mode) needs RC input: "
                         "not supported in SITL")


def offboard_loss_action(value: int) -> str:
    """The action of a ``COM_OBL_RC_ACT`` value."""
    return _OBL_ACTIONS[value]


def geofence_action(value: int) -> str:
    """The action of a ``GF_ACTION`` value."""
    return _GF_ACTIONS[value]


_NAN = float("nan")


def inject_nan(commander, kind: int) -> None:
    """Failure injection (``SYS_FAIL_NAN``): make one quantity NaN from the next step on.

    No accepted parameter makes an observer diverge (the linear observers refuse unstable
    gains, the UDE's integral has an anti-windup, and every filter is discretised exactly), so
    the guard is tested this way, as PX4 tests its failsafes with injected failures. The NaN
    goes through the real code: the attitude into the controller, the estimate out of the
    observer in use (until the observer is rebuilt), the commands out of the controller. The
    wrappers are instance attributes: with 0 they are removed, and nothing costs a thing.
    """
    fc = commander.fc
    observer = fc._observer
    for obj, attr in ((commander, "step"), (observer, "update"), (fc, "step")):
        obj.__dict__.pop(attr, None)
    if kind == 1:
        step = commander.step

        def nan_state(meas, snapshot, wall_now):
            return step(meas._replace(euler_rad=(_NAN, *meas.euler_rad[1:])), snapshot, wall_now)
        commander.step = nan_state
    elif kind == 2:
        update = observer.update
        observer.update = lambda sig: tuple(d * _NAN for d in update(sig))
    elif kind == 3:
        fc_step = fc.step
        fc.step = lambda meas, sp: [w * _NAN for w in fc_step(meas, sp)]
