"""Config errors name the file and the key; signal profiles."""
import math

import pytest

from dobc_sitl_shared.config import ConfigError, load_scenario, load_vehicle
from dobc_sitl_shared.signals import Profile


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_missing_vehicle_key_names_file_and_key(tmp_path):
    good = load_vehicle()
    lines = [f"{k}: {v}" for k, v in good.__dict__.items() if k != "kappa"]
    path = _write(tmp_path, "v.yaml", "\n".join(lines))
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    assert str(path) in str(err.value) and "kappa" in str(err.value)
    assert err.value.key == "kappa"


def test_mistyped_vehicle_key(tmp_path):
    good = load_vehicle()
    lines = [f"{k}: {v}" for k, v in good.__dict__.items()] + ["kapa: 0.006"]
    path = _write(tmp_path, "v.yaml", "\n".join(lines))
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    assert err.value.key == "kapa" and "unknown key" in str(err.value)


def test_wrong_type_and_bad_yaml(tmp_path):
    good = load_vehicle()
    lines = [f"{k}: {v}" for k, v in good.__dict__.items() if k != "m"] + ["m: heavy"]
    with pytest.raises(ConfigError, match="m: must be a number"):
        load_vehicle(_write(tmp_path, "v.yaml", "\n".join(lines)))
    with pytest.raises(ConfigError, match="not valid YAML at line 2"):
        load_vehicle(_write(tmp_path, "bad.yaml", "m: 1\n  l: [\n"))


def test_scenario_errors(tmp_path):
    with pytest.raises(ConfigError, match="no scenario named 'nope'"):
        load_scenario("nope")
    path = _write(tmp_path, "s.yaml", "kind: attitude\nduration_s: 10\nreference: {}\n"
                                      "disturbance:\n  rol: []\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert err.value.key == "disturbance.rol"


def test_signal_component_errors():
    with pytest.raises(ConfigError) as err:
        Profile.from_config([{"type": "sine", "amplitude": 1.0}], "f.yaml", "disturbance.roll")
    assert err.value.key == "disturbance.roll[0].frequency_hz"
    with pytest.raises(ConfigError, match="unknown signal type 'square'"):
        Profile.from_config([{"type": "square"}], "f.yaml", "x")


def test_signal_values():
    prof = Profile.from_config([
        {"type": "step", "value": 2.0, "start": 1.0, "end": 3.0},
        {"type": "sine", "amplitude": 1.0, "frequency_hz": 0.25, "start": 0.0},
        {"type": "ramp", "slope": -1.0, "value": 0.5, "start": 2.0},
    ])
    assert prof(0.0) == pytest.approx(0.0)
    assert prof(1.0) == pytest.approx(2.0 + 1.0)           # sin(pi/2) = 1
    assert prof(2.25) == pytest.approx(2.0 + math.sin(1.125 * math.pi) - 0.25, rel=1e-9)
    assert prof(10.0) == pytest.approx(-0.5 + 0.0, abs=1e-9)
    assert prof.derivative(2.25) == pytest.approx(-1.0 + 0.5 * math.pi * math.cos(1.125 * math.pi), rel=1e-9)


@pytest.mark.parametrize("written, key, says", [
    ("value: 8e-05", "value", "got '8e-05' (text, not a number: write 8.0e-05, unquoted"),
    ("value: 1e9", "value", "got '1e9' (text, not a number: write 1.0e+9, unquoted"),
    ("value: '3'", "value", "got '3' (text, not a number: write 3 unquoted)"),
    ("value: abc", "value", "got 'abc'"),
    ("value: .nan", "value", "must be finite"),
    ("value: 8.0e-5, end: 1.0", "end", "must be after start"),
])
def test_a_scenarios_disturbance_is_checked_when_it_is_read(tmp_path, written, key, says):
    """The scenario loader (what gcs and a campaign read before spawning anything) checks each
    disturbance component as the simulator will, naming the file and the key; a number YAML
    reads as text says how to write it (a YAML float needs a point and a signed exponent)."""
    path = _write(tmp_path, "s.yaml", "kind: attitude\nduration_s: 10\nreference: {}\n"
                                      f"disturbance:\n  roll:\n    - {{type: step, start: 2.0, {written}}}\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert err.value.key == f"disturbance.roll[0].{key}" and str(path) in str(err.value)
    assert says in str(err.value), str(err.value)
    if "write " in says:        # the written advice reads back as the number
        import yaml
        advice = str(err.value).split("write ")[1].split(" unquoted")[0].rstrip(",")
        assert yaml.safe_load(f"v: {advice}")["v"] == float(written.split(": ")[1].strip("'"))
