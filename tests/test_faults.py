"""Faults and payloads in the plant (simulator/faults.py, simulator/payload.py; issue 23).

In process, against hand-computed values: a healthy fault vector is the plant without faults to
the bit (C twin and Python); a rotor's loss of effectiveness scales its thrust (and so the
wrench by eq. 5's mixer); a slower rotor follows its own time constant; a payload changes the
mass of eq. (1); an offset centre of mass gives the torque m g r_c at hover, and a CDOBC flown
with the flight controller estimates it; battery sag lowers the top speed with the energy
drawn; the schema refuses bad items naming file and key.
"""
import math

import pytest
import yaml
from harness import fly, hover_setpoint
from plant_inputs import hopping_inputs

from dobc_sitl_shared.config import (
    ConfigError,
    check_faults,
    check_payload,
    configs_dir,
    load_scenario,
    load_vehicle,
)
from gcs_tools.campaign.spec import expand, load_spec
from simulator import native
from simulator.faults import FaultInputs, FaultSchedule, PlantWithFaults
from simulator.plant import Plant
from simulator.rotors import hover_speed

V = load_vehicle()
H = hover_speed(V)
ARM = V.l / math.sqrt(2.0)
AERO = {"rotor_drag": True, "rotor_flapping": False, "body_drag": False, "ground_effect": True}


def _schedule(faults=(), payload=(), plant=None):
    return FaultSchedule(check_faults(list(faults), "t.yaml"), check_payload(list(payload),
                         "t.yaml"), V, (lambda: plant.omega) if plant else None, "t.yaml")


def _hover_plant(z=1.0, **kw):
    plant = PlantWithFaults(V, compiled=False, **kw)
    plant.reset(pos_enu=(0.0, 0.0, z), omega=(H,) * 4)
    return plant


def _wrench(plant, inputs):
    """(U_z, torques) the derivative gives at the plant's state, level and at rest: from the
    accelerations, U_z = m (a_z + g) and tau = I (p', q', r')."""
    d = plant._f(plant.state, plant.omega, inputs)
    return V.m * (d[5] + V.g), (V.ix * d[9], V.iy * d[10], V.iz * d[11])


@pytest.mark.parametrize("compiled", [False, True] if native.TWIN.available() else [False])
@pytest.mark.parametrize("aerodynamics", [None, AERO])
def test_the_healthy_vector_is_the_plant_without_faults_to_the_bit(compiled, aerodynamics):
    plain = Plant(V, compiled=compiled, aerodynamics=aerodynamics)
    faulty = PlantWithFaults(V, compiled=compiled, aerodynamics=aerodynamics)
    for p in (plain, faulty):
        p.reset(pos_enu=(0.0, 0.0, 0.05), omega=(H,) * 4)
    wind = (1.5, -0.5, 0.2) if aerodynamics else ()
    for cmd, dist in hopping_inputs(H, 7, 1500):
        inputs = dist + wind
        for p, i in ((plain, inputs), (faulty, inputs + faulty.healthy)):
            p.prepare(i)
            p.step(cmd, i)
        assert faulty.state == plain.state


def test_a_fault_changes_nothing_before_its_start():
    faults = [{"kind": "rotor_loss", "rotor": 1, "loss": 0.2, "start_s": 0.5}]
    plain, faulty = Plant(V), PlantWithFaults(V)
    schedule = _schedule(faults)
    inputs = FaultInputs(lambda t: (0.0, 0.0, 0.0, 0.0), schedule)
    for p in (plain, faulty):
        p.reset(pos_enu=(0.0, 0.0, 1.0), omega=(H,) * 4)
    for k in range(600):
        plain.step((H,) * 4, (0.0,) * 4)
        faulty.step((H,) * 4, inputs(k * 0.001))
        assert (faulty.state == plain.state) == (k < 500)


def test_rotor_loss_scales_that_rotors_thrust():
    loss = 0.3
    plant = _hover_plant()
    schedule = _schedule([{"kind": "rotor_loss", "rotor": 2, "loss": loss}])
    f = V.k_f * H * H
    uz, (tx, ty, tz) = _wrench(plant, (0.0,) * 4 + schedule(1.0))
    assert uz == pytest.approx((4.0 - loss) * f, rel=1e-12)
    # Rotor 2 (rear-right) in eq. (5)'s mixer: roll -f2, pitch +f2, yaw +kappa f2.
    assert tx == pytest.approx(ARM * loss * f, rel=1e-9)
    assert ty == pytest.approx(-ARM * loss * f, rel=1e-9)
    assert tz == pytest.approx(-V.kappa * loss * f, rel=1e-9)


def test_a_slow_rotor_follows_its_own_time_constant():
    plant = _hover_plant()
    schedule = _schedule([{"kind": "slow_rotor", "rotor": 3, "time_constant_s": 0.2}])
    cmd = (H + 100.0,) * 4
    d = plant._f(plant.state, cmd, (0.0,) * 4 + schedule(0.0))
    assert d[12:16] == pytest.approx((100.0 / V.t_rot,) * 2 + (100.0 / 0.2, 100.0 / V.t_rot))


def test_a_payload_changes_the_mass_of_eq_1():
    plant = _hover_plant()
    schedule = _schedule(payload=[{"kind": "pick_up", "mass_kg": 0.005, "start_s": 1.0,
                                   "end_s": 2.0}])
    for t, mass in ((0.5, V.m), (1.5, V.m + 0.005), (2.0, V.m)):
        az = plant._f(plant.state, plant.omega, (0.0,) * 4 + schedule(t))[5]
        # Four rotors at hover carry m_0 g: a = (m_0 g - m g) / m.
        assert az == pytest.approx((V.m - mass) * V.g / mass, abs=1e-12)
    drop = _schedule(payload=[{"kind": "drop", "mass_kg": 0.004, "start_s": 3.0}])
    assert drop(0.0)[8] == V.m + 0.004 and drop(3.0)[8] == V.m


def test_a_centre_of_mass_offset_gives_the_torque_m_g_offset_at_hover():
    xc, yc = 0.003, -0.0015
    plant = _hover_plant()
    schedule = _schedule(payload=[{"kind": "com_offset", "offset_m": [xc, yc]}])
    uz, (tx, ty, tz) = _wrench(plant, (0.0,) * 4 + schedule(0.0))
    assert uz == pytest.approx(V.m * V.g, rel=1e-12)
    assert (tx, ty, tz) == pytest.approx((-yc * V.m * V.g, xc * V.m * V.g, 0.0), abs=1e-15)


def test_an_attitude_observer_estimates_the_offset_torque():
    """CDOBC in closed loop with the flight controller: its estimate converges to m g r_c."""
    xc, yc = 0.002, 0.001
    expected = (-yc * V.m * V.g, xc * V.m * V.g)       # 2.7e-4 and 5.5e-4 N m
    plant = PlantWithFaults(V)
    inputs = FaultInputs(lambda t: (0.0,) * 4,
                         _schedule(payload=[{"kind": "com_offset", "offset_m": [xc, yc],
                                             "start_s": 0.5}]))
    run = fly(hover_setpoint(1.0), 3.0, observer="cdobc", dist=inputs, plant=plant)
    late = run.t >= 2.5
    for axis in (0, 1):
        estimate = run.dist_est[late, axis]
        assert estimate.mean() == pytest.approx(expected[axis], rel=0.03)
        assert estimate.std() < 0.02 * abs(expected[axis])
    assert abs(run.dist_est[run.t < 0.5, :2]).max() < 1e-6      # nothing before the offset
    # Rejected: the vehicle is level again, and on its way back from the onset's 3 cm drift.
    assert abs(run.state[late, 6:8]).max() < math.radians(0.5)
    off = abs(run.state[:, 0:3] - (0.0, 0.0, 1.0)).max(axis=1)
    assert off[late].max() < 0.04 and off[-1] < 0.6 * off[late].max()


def test_battery_sag_lowers_the_top_speed_with_the_energy_drawn():
    capacity, ratio, efficiency = 50.0, 0.8, 0.5
    plant = _hover_plant()
    schedule = _schedule([{"kind": "battery_sag", "capacity_j": capacity,
                           "empty_speed_ratio": ratio, "efficiency": efficiency,
                           "start_s": 1.0}], plant=plant)
    power = 4.0 * V.kappa * V.k_f * H ** 3 / efficiency       # 6.8 W at hover
    assert schedule(0.5)[11] == V.omega_max
    assert schedule(1.0)[11] == V.omega_max            # nothing drawn yet
    top = schedule(3.0)[11]             # 2 s at the power of 1 s, the rotors unchanged
    assert top == pytest.approx(V.omega_max * (1.0 - (1.0 - ratio) * 2.0 * power / capacity),
                                rel=1e-12)
    assert schedule(100.0)[11] == pytest.approx(ratio * V.omega_max)    # empty: clamped
    # The plant's command is clamped to the lowered top speed.
    plant.step((5000.0,) * 4, (0.0,) * 4 + schedule(100.0))
    expected = H + (ratio * V.omega_max - H) * (1.0 - math.exp(-V.t_rot ** -1 * 0.001))
    assert plant.omega[0] == pytest.approx(expected, rel=1e-6)


def test_the_schema_refuses_bad_items_naming_file_and_key(tmp_path):
    cases = [
        ({"faults": [{"kind": "rotor_loss", "rotor": 0, "loss": 0.1}]}, "faults[0].rotor"),
        ({"faults": [{"kind": "rotor_loss", "rotor": 1, "loss": 1.2}]}, "faults[0].loss"),
        ({"faults": [{"kind": "slow_rotor", "rotor": 1, "time_constant_s": 0}]},
         "faults[0].time_constant_s"),
        ({"faults": [{"kind": "battery_sag", "capacity_j": 10, "empty_speed_ratio": 0.8,
                      "drawn_j": 10}]}, "faults[0].drawn_j"),
        ({"faults": [{"kind": "melt"}]}, "faults[0].kind"),
        ({"faults": [{"kind": "rotor_loss", "rotor": 1, "loss": 0.1, "when": 3}]},
         "faults[0].when"),
        ({"payload": [{"kind": "pick_up", "mass_kg": -0.01}]}, "payload[0].mass_kg"),
        ({"payload": [{"kind": "pick_up", "mass_kg": 0.01, "start_s": 5, "end_s": 4}]},
         "payload[0].end_s"),
        ({"payload": [{"kind": "com_offset", "offset_m": [0.01]}]}, "payload[0].offset_m"),
        ({"payload": {"kind": "drop"}}, "payload"),
    ]
    base = "kind: attitude\nduration_s: 1\nreference: {}\n"
    for extra, key in cases:
        path = tmp_path / "s.yaml"
        path.write_text(base + yaml.safe_dump(extra))
        with pytest.raises(ConfigError) as err:
            load_scenario(path)
        assert err.value.key == key and err.value.path == str(path), str(err.value)
    with pytest.raises(ConfigError, match=r"payload\[0\].offset_m: must lie inside the rotors'"):
        _schedule(payload=[{"kind": "com_offset", "offset_m": [0.05, 0.0]}])


def _short_spec(tmp_path):
    """A function of a SPEC's factors giving the file of a one-flight SPEC of ``short``."""
    def spec(factors):
        path = tmp_path / "spec.yaml"
        path.write_text(yaml.safe_dump({"name": "t", "scenarios": ["short"], "observers": ["cdobc"],
                                        "seeds": 1, "factors": factors}))
        return path
    return spec


def test_campaign_factors_set_the_first_item_of_their_kind_or_add_one(tmp_path):
    spec = _short_spec(tmp_path)
    tasks = expand(load_spec(spec({"faults.rotor_loss.loss": [0.1, 0.4],
                                   "payload.com_offset.x_m": [0.004],
                                   "payload.pick_up.mass_kg": [0, 0.003]})))
    flown = {(t.factors["faults.rotor_loss.loss"], t.factors["payload.pick_up.mass_kg"]):
             (t.scenario_yaml["faults"], t.scenario_yaml["payload"]) for t in tasks}
    assert flown[(0.4, 0.003)] == ([{"kind": "rotor_loss", "rotor": 1, "loss": 0.4}],
                                   [{"kind": "com_offset", "offset_m": [0.004, 0.0]},
                                    {"kind": "pick_up", "mass_kg": 0.003}])
    assert flown[(0.1, 0)][1] == [{"kind": "com_offset", "offset_m": [0.004, 0.0]}]   # 0: none
    for factors, key, what in (({"faults.rotor_loss.loss": [0.5, 1.5]}, "faults.rotor_loss.loss",
                                "faults[0].loss: must be at most 1"),
                               ({"faults.battery_sag.capacity_j": {"from": 10, "to": 100, "num": 3}},
                                "faults.battery_sag.capacity_j",
                                "faults[0].empty_speed_ratio: missing key")):
        with pytest.raises(ConfigError) as err:
            load_spec(spec(factors))
        assert err.value.key == f"factors.{key}" and what in str(err.value)


def test_a_start_factor_times_the_item_in_flight_and_refuses_one_that_changes_nothing(tmp_path):
    spec = _short_spec(tmp_path)
    # Listed before the factor that adds the item, applied after it.
    tasks = expand(load_spec(spec({"faults.rotor_loss.start_s": [4.0, 6.5],
                                   "faults.rotor_loss.loss": [0.2],
                                   "payload.pick_up.mass_kg": [0, 0.003],
                                   "payload.pick_up.start_s": [3.0]})))
    flown = {(t.factors["faults.rotor_loss.start_s"], t.factors["payload.pick_up.mass_kg"]):
             (t.scenario_yaml["faults"], t.scenario_yaml["payload"]) for t in tasks}
    assert len(tasks) == 4 and flown[(6.5, 0.003)] == (
        [{"kind": "rotor_loss", "rotor": 1, "loss": 0.2, "start_s": 6.5}],
        [{"kind": "pick_up", "mass_kg": 0.003, "start_s": 3.0}])
    assert flown[(4.0, 0)][1] == []                 # a mass of 0: nothing carried, nothing timed
    for factors, what in (({"faults.rotor_loss.start_s": [4.0]},
                           "scenario short has no faults item of kind rotor_loss: give it one, or "
                           "add the factor faults.rotor_loss.loss"),
                          ({"payload.com_offset.start_s": [4.0], "payload.com_offset.x_m": [0.002],
                            "faults.rotor_loss.start_s": [4.0, 12.0],
                            "faults.rotor_loss.loss": [0.1]},
                           "12.0 s is not before scenario short's duration_s (12 s)")):
        with pytest.raises(ConfigError) as err:
            load_spec(spec(factors))
        assert err.value.key == "factors.faults.rotor_loss.start_s" and what in str(err.value)


@pytest.mark.parametrize("name, flights", [("faults-rotor-loss", 720), ("faults-com-offset", 720),
                                           ("faults-rotor-loss-in-flight", 900),
                                           ("faults-com-offset-in-flight", 900)])
def test_the_shipped_fault_campaigns_load_and_expand(name, flights):
    tasks = expand(load_spec(configs_dir() / "campaigns" / f"{name}.yaml"))
    assert len(tasks) == flights
    starts = {item["start_s"] for t in tasks
              for item in t.scenario_yaml.get("faults", []) + t.scenario_yaml.get("payload", [])
              if "start_s" in item}
    assert starts == ({4.0} if name.endswith("in-flight") else set())
