"""The controller choice (issue 25): ``CTRL_TYPE``, ``autopilot --controller``, the campaign's
``controllers``, and the refusals (unknown name, not implemented, switching while armed).

In-process, on the product's objects (the flight controller, its parameter table, the CLI
parsers, the SPEC loader); the flights through the SITL are in ``test_sitl_controllers.py``.
"""
from __future__ import annotations

import pytest

from autopilot import cli as ap_cli
from autopilot.control import registry
from autopilot.flight_controller import FlightController
from autopilot.parameters import ParamError
from dobc_sitl_shared.config import ConfigError
from dobc_sitl_shared.controllers import CONTROLLERS, controller_name
from gcs_tools.campaign.spec import expand, load_spec


def test_the_registry_follows_the_protocol_names():
    assert list(registry.CONTROLLERS) == list(CONTROLLERS)
    assert CONTROLLERS[0] == "backstepping" and registry.IMPLEMENTED["backstepping"] is None
    for name, cls in registry.IMPLEMENTED.items():
        assert cls is None or cls.name == name
    assert controller_name(4) == "se3"
    with pytest.raises(ValueError, match="numbers no controller"):
        controller_name(5)


def test_unknown_and_unwritten_controllers_are_refused_with_the_valid_names(vehicle, config):
    with pytest.raises(ParamError, match="unknown controller 'lqr'; one of backstepping, pid, "
                                         "mellinger, indi, se3"):
        registry.check("lqr")
    pending = [n for n in CONTROLLERS if n not in registry.IMPLEMENTED]
    for name in pending:
        with pytest.raises(ParamError, match="not implemented yet; implemented: backstepping"):
            FlightController(vehicle, config, controller=name)
    fc = FlightController(vehicle, config)
    for name in pending:
        with pytest.raises(ParamError, match="not implemented yet"):
            fc.params.set("CTRL_TYPE", CONTROLLERS.index(name))
        assert fc.controller_name == "backstepping"


def test_autopilot_cli_refuses_an_unknown_controller_in_one_line(capsys):
    with pytest.raises(SystemExit):
        ap_cli.build_parser().parse_args(["--controller", "lqr"])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == ("autopilot: error: argument --controller: unknown controller 'lqr'; one of "
                   "backstepping, pid, mellinger, indi, se3")
    args = ap_cli.build_parser().parse_args([])
    assert args.controller == "backstepping" and args.observer is None


def test_switching_the_controller_while_armed_is_refused_with_the_reason(vehicle, config):
    fc = FlightController(vehicle, config)
    armed = [True]
    fc.armed = lambda: armed[0]
    other = next(n for n in registry.IMPLEMENTED if n != "backstepping") \
        if len(registry.IMPLEMENTED) > 1 else "se3"
    with pytest.raises(ParamError, match="cannot change while armed \\(backstepping in use\\); "
                                         "land and disarm first"):
        fc.params.set("CTRL_TYPE", CONTROLLERS.index(other))
    assert fc.controller_name == "backstepping" and fc.params.get("CTRL_TYPE") == 0


def _spec(tmp_path, text):
    path = tmp_path / "spec.yaml"
    path.write_text("name: c\nscenarios: [waypoint]\nobservers: [none]\nseeds: 1\n" + text)
    return path


def test_a_campaign_takes_controllers_as_a_factor(tmp_path):
    spec = load_spec(_spec(tmp_path, "controllers: [backstepping]\n"))
    assert [f.name for f in spec.factors] == ["controller"]
    (task,) = expand(spec)
    assert task.factors == {"controller": "backstepping"} and task.params == {"CTRL_TYPE": 0}
    pending = next((n for n in CONTROLLERS if n not in registry.IMPLEMENTED), None)
    if pending:
        with pytest.raises(ConfigError, match="controllers.*not implemented yet"):
            load_spec(_spec(tmp_path, f"controllers: [{pending}]\n"))
    with pytest.raises(ConfigError, match="unknown controller 'lqr'"):
        load_spec(_spec(tmp_path, "controllers: [lqr]\n"))
    indi = tmp_path / "indi.yaml"
    indi.write_text("name: c\nscenarios: [waypoint]\nobservers: [none, cdobc]\nseeds: 1\n"
                    "controllers: [se3, indi]\n")
    with pytest.raises(ConfigError, match="controllers.*controller indi takes no observer "
                                          "\\(cdobc is listed\\)"):
        load_spec(indi)
    assert len(expand(load_spec(_spec(tmp_path, "controllers: [indi, se3]\n")))) == 2
    with pytest.raises(ConfigError, match="not both"):
        load_spec(_spec(tmp_path, "controllers: [backstepping]\n"
                                  "factors: {controller: [backstepping]}\n"))
