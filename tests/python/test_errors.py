"""Errors reach Python as exceptions carrying the CLI's one line."""

import numpy as np
import pytest

import rotorbench as rb
from conftest import SOURCE_DIR, cli_error


def test_a_bad_key_in_a_preset_file_names_file_line_and_key(tmp_path):
    text = open(f"{SOURCE_DIR}/presets/vehicles/enroute_qc730.toml").read()
    lines = text.splitlines()
    at = next(i for i, s in enumerate(lines) if s.strip().startswith("mass"))
    lines.insert(at + 1, 'masss = { value = 1.0, unit = "kg" }')
    bad = tmp_path / "bad.toml"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(rb.InputError) as e:
        rb.load_vehicle(str(bad))
    assert isinstance(e.value, ValueError)
    assert e.value.file == str(bad) and e.value.line == at + 2 and "masss" in e.value.key
    assert str(e.value) == cli_error("run", "--vehicle", bad, "--maneuver", "hover")
    assert str(e.value).startswith(f"{bad}:{at + 2}: ")


def test_a_bad_set_key_says_what_the_cli_says():
    with pytest.raises(rb.InputError) as e:
        rb.load_vehicle("enroute_qc730", set={"body.nope": 3})
    assert e.value.key == "body.nope" and e.value.file.endswith("enroute_qc730.toml")
    assert str(e.value) == cli_error("run", "--set", "body.nope=3")


def test_a_set_value_without_a_valid_unit():
    with pytest.raises(rb.InputError) as e:
        rb.load_vehicle("enroute_qc730", set={"body.mass": "3 furlongs"})
    assert str(e.value) == cli_error("run", "--set", "body.mass=3 furlongs")


def test_unknown_effect_maneuver_dt_integrator():
    with pytest.raises(rb.InputError) as e:
        rb.load_vehicle("enroute_qc730", effects={"warp_drive": True})
    assert str(e.value) == cli_error("run", "--effect", "warp_drive=on")
    v = rb.load_vehicle("enroute_qc730")
    for kw, args in (({"maneuver": "no_such_maneuver"}, ("--maneuver", "no_such_maneuver")),
                     ({"maneuver": "hover", "dt": -1.0}, ("--dt", "-1")),
                     ({"maneuver": "hover", "integrator": "leapfrog"}, ("--integrator", "leapfrog"))):
        with pytest.raises(rb.InputError) as e:
            rb.simulate(v, **kw)
        assert str(e.value) == cli_error("run", *args)


def test_a_refused_run_is_a_value_error_with_the_engine_reason():
    v = rb.load_vehicle("enroute_qc730")
    with pytest.raises(ValueError) as e:
        rb.simulate(v, maneuver="hover", dt=0.1)
    assert not isinstance(e.value, rb.InputError)
    assert str(e.value) == cli_error("run", "--maneuver", "hover", "--dt", "0.1") == "dt must be <= 0.05 s"
    with pytest.raises(ValueError, match=r"shape \(rows, 4\)"):
        rb.simulate(v, inputs=np.zeros((3, 2)), t=[0, 1, 2])


def test_a_trim_that_cannot_be_reached_is_a_runtime_error():
    heavy = rb.load_vehicle("enroute_qc730", set={"body.mass": 300.0})
    with pytest.raises(RuntimeError) as e:
        rb.trim(heavy)
    assert str(e.value) == cli_error("trim", "--set", "body.mass=300")


def test_a_malformed_log_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("# format: rotorbench log csv v1\nt,p,q,r\n0,0,0,0\n0.001,x,0,0\n")
    with pytest.raises(rb.InputError) as e:
        rb.read_log(str(bad))
    assert e.value.file == str(bad) and e.value.line == 4
    assert str(e.value) == cli_error("run", "--replay", bad)
    with pytest.raises(rb.InputError, match="cannot open"):
        rb.read_log(str(tmp_path / "missing.csv"))
