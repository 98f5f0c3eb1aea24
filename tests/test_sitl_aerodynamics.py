"""With every aerodynamic coefficient zero, the flights of docs/results/metrics.json are unchanged
to the last digit, through the whole SITL (issue 23).

Each documented flight is flown again by ``gcs fly --spawn``'s path (``fly_once``) with its
scenario given every drag term (``aerodynamics: {rotor_drag, rotor_flapping, body_drag: true}``)
and a wind with turbulence and a gust, and the simulator given a vehicle file whose aerodynamic
coefficients are all zero: the plant then integrates the aerodynamic derivative (in C), takes the
wind as inputs and draws the turbulence from its own stream, and must give the paper's flight to
the last digit of every metric (ground effect, which has no coefficient, stays off).

Eighteen flights of 80 to 200 s of simulation time are ten minutes of the suite's two cores, so
the suite flies one: waypoint/cdobc, the documented flight no other test flies to the last digit
(tests/test_sitl_side_by_side.py flies trajectory/udebc and trajectory/cdobc, the spiral under the
observer most sensitive to any change, without aerodynamics; the in-process test of
tests/test_aerodynamics.py covers the aerodynamic plant's identity for the rest);
``DOBC_ALL_DOCUMENTED_FLIGHTS=1`` flies all eighteen.
"""
import json
import os

import pytest
import yaml
from sitl import ROOT

from dobc_sitl_shared.config import AERO_KEYS, configs_dir, load_scenario
from gcs_tools.run_flight import fly_once

RESULTS = ROOT / "docs" / "results" / "metrics.json"
# As in tests/test_sitl_side_by_side.py: what differs from run to run and is not the flight.
NOT_THE_FLIGHT = {"wall_time_s", "flight_wall_time_s", "log", "sim_time_s", "window_s"}
DOCUMENTED = json.loads(RESULTS.read_text())
IN_THE_SUITE = {("waypoint", "cdobc")}
EVERY_FLIGHT = os.environ.get("DOBC_ALL_DOCUMENTED_FLIGHTS", "") not in ("", "0")
FLOWN = [m for m in DOCUMENTED if EVERY_FLIGHT or (m["scenario"], m["observer"]) in IN_THE_SUITE]
WIND = {"mean_enu_m_s": [2.5, -1.0, 0.0],
        "turbulence": {"altitude_m": 3.0, "w20_m_s": 7.7},
        "gusts": [{"amplitude_m_s": 2.0, "length_m": 5.0, "start_s": 20.0,
                   "direction_enu": [0.0, 1.0, 0.0]}]}


@pytest.fixture(scope="module")
def zero_vehicle(tmp_path_factory):
    data = yaml.safe_load((configs_dir() / "vehicle" / "crazyflie2.yaml").read_text())
    data.update({key: 0.0 for key in AERO_KEYS if key not in ("r_rotor", "h_rotor")})
    path = tmp_path_factory.mktemp("vehicle") / "zero-aero.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("documented", FLOWN,
                         ids=[f"{m['scenario']}-{m['observer']}" for m in FLOWN])
def test_zero_coefficients_fly_the_documented_flight_to_the_last_digit(documented, zero_vehicle,
                                                                        tmp_path):
    spec = yaml.safe_load(open(load_scenario(documented["scenario"]).path))
    spec.update(aerodynamics={"rotor_drag": True, "rotor_flapping": True, "body_drag": True},
                wind=WIND)
    scenario = tmp_path / f"{documented['scenario']}.yaml"
    scenario.write_text(yaml.safe_dump(spec))
    assert load_scenario(scenario).wind is not None
    flown = fly_once(str(scenario), documented["observer"], documented["seed"], "max",
                     str(tmp_path / "flight.mcap"), quiet=True,
                     sim_args=("--vehicle", str(zero_vehicle)))
    assert _the_flight(flown) == _the_flight(documented)


GUST_METRICS = {"gust_peak_deviation_m", "gust_recovery_time_s"}


def _the_flight(metrics: dict) -> dict:
    """The metrics that describe the flight, but the gust's: the wind here has a gust and the
    documented flights none, so those two (and their reasons) are measured only here."""
    out = {k: v for k, v in metrics.items() if k not in NOT_THE_FLIGHT | GUST_METRICS}
    out["missing"] = {k: v for k, v in out.get("missing", {}).items() if k not in GUST_METRICS}
    return out
