"""ParamSpec / ParameterTable, and the flight controller's parameter set."""
from __future__ import annotations

import pytest
import yaml

from autopilot.flight_controller import FlightController
from autopilot.observers.registry import REGISTRY
from autopilot.parameters import ParamError, ParameterTable, ParamSpec, spec_from_config
from dobc_sitl_shared.config import ConfigError, configs_dir, load_controller, load_vehicle


@pytest.fixture
def table():
    return ParameterTable([ParamSpec("GAIN", 1.0, 0.0, 2.0, description="a gain"),
                           ParamSpec("CHOICE", 1, 0, 5, "int", "a choice")])


@pytest.fixture(scope="module")
def controller():
    return FlightController(load_vehicle(), load_controller())


def test_out_of_range_is_refused_and_the_old_value_kept(table):
    with pytest.raises(ParamError, match="outside"):
        table.set("GAIN", 2.5)
    assert table.get("GAIN") == 1.0
    with pytest.raises(ParamError):
        table.set("GAIN", -1e-9)
    assert table.get("GAIN") == 1.0
    assert table.set("GAIN", 2.0) == 2.0


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "1.0", None, True])
def test_non_numbers_are_refused(table, bad):
    with pytest.raises(ParamError):
        table.set("GAIN", bad)
    assert table.get("GAIN") == 1.0


def test_integers_stay_integers(table):
    assert table.set("CHOICE", 3.0) == 3
    assert isinstance(table.get("CHOICE"), int)
    with pytest.raises(ParamError, match="integer"):
        table.set("CHOICE", 2.5)
    assert table.get("CHOICE") == 3


def test_unknown_names_are_refused(table):
    with pytest.raises(ParamError, match="unknown"):
        table.set("NOPE", 1.0)
    with pytest.raises(ParamError):
        table.get("NOPE")


def test_order_and_index_are_stable(table):
    assert table.names() == ["GAIN", "CHOICE"]
    assert [table.index(n) for n in table.names()] == [0, 1]


def test_specs_are_checked():
    with pytest.raises(ValueError, match="16"):
        ParamSpec("A_NAME_THAT_IS_17", 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="outside"):
        ParamSpec("X", 3.0, 0.0, 1.0)
    with pytest.raises(ValueError):
        ParamSpec("X", 0.5, 0.0, 1.0, "double")


def test_a_listener_can_refuse_and_the_value_is_restored(table):
    seen = []

    def listener(name, value):
        seen.append(value)
        if value > 1.5:
            raise ParamError("too much for the filter")

    table.subscribe(listener)
    table.set("GAIN", 1.2)
    with pytest.raises(ParamError, match="too much"):
        table.set("GAIN", 1.8)
    assert table.get("GAIN") == 1.2
    assert seen == [1.2, 1.8, 1.2]


def test_yaml_errors_name_the_key(tmp_path):
    path = tmp_path / "x.yaml"
    with pytest.raises(ConfigError, match="x.yaml: sec.k: missing key"):
        spec_from_config({}, "k", path, "sec", name="K", min=0, max=1, description="", source="")
    with pytest.raises(ConfigError, match="outside"):
        spec_from_config({"k": 7.0}, "k", path, "sec", name="K", min=0, max=1, description="",
                         source="")


def test_every_parameter_is_documented(controller):
    params = controller.params
    for name in params.names():
        spec = params.spec(name)
        assert len(name) <= 16
        assert spec.description and spec.source
        assert spec.min <= params.get(name) <= spec.max


def test_defaults_are_the_yaml_values(controller):
    folder = configs_dir() / "controllers"
    obs = yaml.safe_load((folder / "observers.yaml").read_text())
    bs = yaml.safe_load((folder / "backstepping.yaml").read_text())
    pos = yaml.safe_load((folder / "position.yaml").read_text())
    p = controller.params.get
    assert p("BS_PHI_A1") == bs["phi"]["alpha1"] == 6.0          # Table A2
    assert p("BS_Z_A2") == bs["z"]["alpha2"] == 1.0              # Table A2
    assert p("POS_KV_Y") == pos["gains"]["kv_y"] == 3.0          # eq. 25
    assert p("CDOB_KD") == obs["cdobc"]["kd"] == 0.005           # Table A3
    assert p("OEB_PSI_KP") == obs["oebdobc"]["psi"]["kp"] == 0.2  # Table A4
    assert p("EID_PSI_L1") == obs["eidbc"]["psi"]["l1"] == 0.8778  # Table A5
    assert p("EID_TE") == 100.0                                   # Appendix 5
    assert p("TD_THE_L2") == obs["tddobc"]["theta"]["l2"] == 0.003  # Table A6
    assert p("UDE_PHI_T") == obs["udebc"]["phi"]["t_s"] == 0.001  # Table A7
    assert list(REGISTRY)[p("DOB_OBSERVER")] == obs["default"]


def test_the_parameter_set_covers_every_observer(controller):
    names = controller.params.names()
    for prefix in ("BS_", "POS_", "CDOB_", "OEB_", "EID_", "TD_", "UDE_", "FOBS_"):
        assert any(n.startswith(prefix) for n in names)
    assert names[-1] == "CTRL_TYPE"      # the controller choice, after the observers'
    assert len(names) == 51     # with the force observer's 3 (issue 23)
