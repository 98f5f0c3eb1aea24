"""The baseline controllers in one process with the plant (issue 25): the PID's unit
conversions one by one, each controller's closed loop at hover linearised (its eigenvalues
inside the unit circle), and an observer's estimate subtracted from a baseline's torques.

The SITL flights are in ``test_sitl_controllers.py``; ``se3`` against RotorPy in ``test_se3.py``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from harness import fly

from autopilot.control import pid as pid_module
from autopilot.flight_controller import FlightController, MeasuredState, Setpoint
from simulator.plant import Plant

HOVER = Setpoint(mode="position", pos_m=(0.0, 0.0, 1.0), yaw_rad=0.0)


def _pid(vehicle, config):
    return FlightController(vehicle, config, observer="none", controller="pid")


# ---------------------------------------------------------------- the PID's unit conversions
def test_degrees_and_the_legacy_pitch_sign():
    # 0.1 rad nose down (FLU theta > 0) is a legacy pitch of -5.73 deg (positive nose up)
    roll, pitch, yaw = pid_module.to_firmware_attitude(0.2, 0.1, -0.3)
    assert (roll, pitch, yaw) == pytest.approx((11.459156, -5.729578, -17.188734), abs=1e-6)
    # the gyro's pitch rate is negated as the firmware's rate loop takes it
    assert pid_module.to_firmware_rates(1.0, 1.0, -1.0) == pytest.approx(
        (57.29578, -57.29578, -57.29578), abs=1e-5)


def test_pwm_to_newtons_through_the_crazyflie_2_0_map(config):
    tmap = config["pid"]["thrust_map"]
    # Foerster 2015's map: 0.5485 mN at 0, 0.0653 N a motor at the firmware's thrust base 36000
    assert pid_module.pwm_to_newton(0.0, tmap) == pytest.approx(5.48456e-4, rel=1e-12)
    assert pid_module.pwm_to_newton(36000.0, tmap) == pytest.approx(
        2.130295e-11 * 36000.0**2 + 1.032633e-6 * 36000.0 + 5.48456e-4, rel=1e-12)
    assert 4 * pid_module.pwm_to_newton(36000.0, tmap) == pytest.approx(0.2613, abs=1e-4)
    assert 4 * pid_module.pwm_to_newton(65535.0, tmap) == pytest.approx(0.6388, abs=1e-4)
    for u in (0.0, 20000.0, 36000.0, 65535.0):
        assert pid_module.newton_to_pwm(pid_module.pwm_to_newton(u, tmap), tmap) == \
            pytest.approx(u, abs=1e-6)


def test_the_legacy_mixers_commands_become_the_papers_torque_signs(vehicle, config):
    """A positive roll command raises the left motors (+U_phi); a positive (legacy, nose-up)
    pitch command the front ones (-U_theta); a positive yaw command (the rate loop's output
    negated) motors 1 and 3 (-U_psi)."""
    law = _pid(vehicle, config)._law
    law.thrust_pwm = 36000.0
    base = pid_module.pwm_to_newton(36000.0, law.thrust_map)
    signs = []
    for commands in ((1000.0, 0.0, 0.0), (0.0, 1000.0, 0.0), (0.0, 0.0, 1000.0)):
        law.commands = commands
        f = np.array(law.motor_thrusts())
        arm = vehicle.l / math.sqrt(2.0)
        torque = (arm * (-f[0] - f[1] + f[2] + f[3]), arm * (-f[0] + f[1] + f[2] - f[3]),
                  vehicle.kappa * (-f[0] + f[1] - f[2] + f[3]))
        signs.append(np.sign(np.round(torque, 12)))
        assert f.sum() == pytest.approx(4 * base, rel=1e-3)     # the collective (nearly) unchanged
    assert np.array_equal(signs, [[1, 0, 0], [0, -1, 0], [0, 0, -1]])


def test_the_pid_runs_its_loops_at_the_firmwares_rates(vehicle, config):
    fc = _pid(vehicle, config)
    law = fc._law
    assert (law._pos_every, law._att_every) == (10, 2)          # 100 Hz and 500 Hz at 1 kHz
    fc.reset()
    thrusts, rates = [], []
    for k in range(20):
        state = MeasuredState(k * 1e-3, (0.0, 0.0, 1.0 - 1e-3 * k), (0.0, 0.0, -0.1), (0.0,) * 3,
                              (0.0, 0.01 * k, 0.0))
        fc.step(state, HOVER)
        thrusts.append(law.thrust_pwm)
        rates.append(law.commands[1])
    assert len(set(thrusts[:10])) == 1 and thrusts[10] != thrusts[9]        # every 10 steps
    assert all(rates[k] == rates[k + 1] for k in range(0, 20, 2))           # every 2 steps
    assert all(rates[k + 1] != rates[k + 2] for k in range(0, 18, 2))


def test_the_pid_limits_tilt_to_20_degrees_and_speed_to_1_m_s(vehicle, config):
    fc = _pid(vehicle, config)
    run = fly(Setpoint(mode="position", pos_m=(4.0, 0.0, 1.0)), 4.0, controller=fc)
    tilt = np.degrees(np.abs(run.state[:, 7])).max()
    assert 15.0 < tilt < 21.0           # the set point is limited to 20 deg (the rate loop lags)
    # the position PID's output (the velocity set point) is limited to 1.1 x 1 m/s: the cruise
    speed = run.state[1500:2500, 3]
    print(f"pid: tilt up to {tilt:.2f} deg, cruise speed {speed.min():.3f} to {speed.max():.3f} m/s")
    assert 1.0 < speed.min() and speed.max() < 1.2
    assert run.state[-1, 0] > 2.5


# ---------------------------------------------------------------- closed loop at hover
class _Item:
    """One number of a controller's state: ``obj.name`` or ``obj.name[index]``."""

    def __init__(self, obj, name, index=None):
        self.obj, self.name, self.index = obj, name, index

    def get(self):
        v = getattr(self.obj, self.name)
        return v if self.index is None else v[self.index]

    def set(self, value):
        if self.index is None:
            setattr(self.obj, self.name, value)
        else:
            v = list(getattr(self.obj, self.name))
            v[self.index] = value
            setattr(self.obj, self.name, type(getattr(self.obj, self.name))(v))


class _Filter:
    """One of a CommandFilter's two states (``r``, ``r_dot``) between steps (after the
    transition it owes for the last input)."""

    def __init__(self, f, index):
        self.f, self.index = f, index

    def get(self):
        return self.f.state[self.index]

    def set(self, value):
        x = list(self.f.state)
        x[self.index] = value
        self.f.hold(*x)


def _states(law):
    """The controller's states that act: a PID's integral with ki != 0 and last measurement
    with kd != 0 (the others change nothing but themselves: eigenvalues 1 and 0); Mellinger's
    position integrals, its yaw-attitude integral and its last roll and pitch rate errors."""
    if law is None or law.name == "se3":
        return []
    if law.name == "indi":      # its outer (position, velocity) loops' and its filters' states
        loops = [*law._outer._pos, *law._outer._vel]
        items = ([_Item(lp, "integ") for lp in loops if lp.ki]
                 + [_Item(lp, "prev") for lp in loops if lp.kd])
        for f in (*law.rate_filters, *law.torque_filters):
            items += [_Filter(f, 0), _Filter(f, 1)]
        return items
    if law.name == "mellinger":
        return ([_Item(law, "i_pos", k) for k in range(3)] + [_Item(law, "i_att", 2)]
                + [_Item(law, "_prev_ew", k) for k in range(3)])
    loops = [*law._pos, *law._vel, *law._att, *law._rate]
    return ([_Item(lp, "integ") for lp in loops if lp.ki]
            + [_Item(lp, "prev") for lp in loops if lp.kd])


def _closed_loop_map(vehicle, config, controller, period):
    """One period of the SITL's loop (command at k held from k to k+1) as z -> z', where z is
    the plant's 16 states, the autopilot's rotor model and last command, and the controller's
    states (:func:`_states`)."""
    fc = FlightController(vehicle, config, observer="none", controller=controller)
    plant = Plant(vehicle, 1e-3)
    h = math.sqrt(vehicle.m * vehicle.g / (4 * vehicle.k_f))
    plant.reset(pos_enu=(0.0, 0.0, 1.0), omega=(h,) * 4)
    fc.reset((h,) * 4)
    # settle at hover (the integrals take up the PID's thrust-base deficit), then a whole period
    for k in range(12000):
        s = plant.state
        plant.step(fc.step(MeasuredState(k * 1e-3, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]),
                                         tuple(s[9:12])), HOVER))
    law = fc._law
    states = _states(law)

    rotors = fc._rotors

    def get():
        return np.array([*plant.state, *rotors.omega, *fc._omega,
                         *(item.get() for item in states)])

    def step(z):
        plant.state = [float(v) for v in z[:16]]
        rotors.omega = [float(v) for v in z[16:20]]      # the rotor model (eq. 7), INDI's input
        rotors.drop()
        fc._omega = [float(v) for v in z[20:24]]         # the command it holds over the step
        for item, v in zip(states, z[24:]):
            item.set(float(v))
        if hasattr(law, "_tick"):
            law._tick = 0
            law._mode = "position"
        for k in range(period):
            s = plant.state
            plant.step(fc.step(MeasuredState(0.0, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]),
                                             tuple(s[9:12])), HOVER))
        return get()

    return get(), step


@pytest.mark.parametrize("controller, period, slowest",
                         [("se3", 1, -1.0), ("pid", 10, -0.02), ("mellinger", 2, -0.005),
                          ("indi", 10, -0.02)])
def test_the_closed_loop_at_hover_is_stable(vehicle, config, controller, period, slowest):
    """Every eigenvalue of one period's Jacobian inside the unit circle, the slowest mode's
    continuous-time equivalent ``ln|lambda| / T`` below ``slowest`` (1/s): se3 about -1.6 (its
    position gains), the PID about -0.04 (the velocity loops' integrals, ki = 1), Mellinger about
    -0.008 (its integrals: a two-minute mode)."""
    z0, step = _closed_loop_map(vehicle, config, controller, period)
    assert np.abs(step(z0.copy()) - z0)[:12].max() < 1e-5          # an equilibrium
    n = len(z0)
    jac = np.empty((n, n))
    for i in range(n):
        eps = 1e-6 * max(1.0, abs(z0[i]))
        up, down = z0.copy(), z0.copy()
        up[i] += eps
        down[i] -= eps
        jac[:, i] = (step(up) - step(down)) / (2 * eps)
    eig = np.linalg.eigvals(jac)
    worst = np.abs(eig).max()
    # continuous-time equivalents of the slowest modes, for the report
    slow = sorted(np.log(eig[np.abs(eig) > 1e-9]).real / (period * 1e-3))[-3:]
    print(f"{controller}: spectral radius {worst:.6f} per {period} ms; slowest modes "
          + ", ".join(f"{s:.3f}" for s in slow) + " 1/s")
    assert worst < 1.0 and slow[-1] < slowest


# ---------------------------------------------------------------- observers on a baseline
@pytest.mark.parametrize("controller", ["se3", "pid", "mellinger"])
def test_an_observer_corrects_a_baselines_torque(vehicle, config, controller):
    """A constant roll torque of 1e-4 N m (a tenth of the torque limit): with CDOBC's estimate
    subtracted the roll offset of the baseline alone shrinks and the estimate is the torque."""
    def roll_offset(observer):
        fc = FlightController(vehicle, config, observer=observer, controller=controller)
        run = fly(HOVER, 3.0, controller=fc, dist=lambda t: (1e-4, 0.0, 0.0, 0.0))
        tail = slice(-500, None)
        return (np.abs(run.state[tail, 6]).mean(), np.abs(run.state[tail, 1]).mean(),
                run.dist_est[tail, 0].mean())
    roll_none, y_none, _ = roll_offset("none")
    roll_cdobc, y_cdobc, estimate = roll_offset("cdobc")
    print(f"{controller}: roll offset {roll_none:.2e} rad alone, {roll_cdobc:.2e} with cdobc; "
          f"y offset {y_none:.3f} / {y_cdobc:.3f} m; estimate {estimate:.3e} N m")
    assert estimate == pytest.approx(1e-4, rel=0.05)
    assert y_cdobc < 0.5 * y_none or y_none < 0.01
    assert roll_cdobc <= roll_none + 1e-4


def test_indi_rejects_the_torque_alone_and_refuses_an_observer(vehicle, config):
    """INDI's increment holds the applied torque: an observer's estimate subtracted every step
    would be integrated, so it is refused with the reason; alone it rejects the 1e-4 N m."""
    from autopilot.parameters import ParamError
    with pytest.raises(ParamError, match="indi controller takes no observer \\(cdobc\\): its "
                                         "torque command is incremental"):
        FlightController(vehicle, config, observer="cdobc", controller="indi")
    fc = FlightController(vehicle, config, observer="none", controller="indi")
    with pytest.raises(ParamError, match="takes no observer \\(udebc\\)"):
        fc.params.set("DOB_OBSERVER", 5)
    run = fly(HOVER, 3.0, controller=fc, dist=lambda t: (1e-4, 0.0, 0.0, 0.0))
    roll, y = np.abs(run.state[-500:, 6]).mean(), np.abs(run.state[-500:, 1]).mean()
    print(f"indi: roll offset {roll:.2e} rad, y offset {y:.3f} m under 1e-4 N m")
    assert roll < 3e-3 and y < 0.01
