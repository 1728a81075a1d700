"""load_vehicle and Vehicle: presets, overrides, effects, fragments, pickling."""

import pickle

import numpy as np
import pytest

import rotorbench as rb


def test_preset_values_in_si_and_frd():
    v = rb.load_vehicle("enroute_qc730")
    assert v.name == "enroute_qc730"
    assert v.n_rotors == 4
    assert v.mass_kg == pytest.approx(3.08)
    J = v.inertia
    assert J.shape == (3, 3)
    np.testing.assert_allclose(J, J.T)
    assert np.all(np.linalg.eigvalsh(J) > 0)
    # Seed 000 Table 3.1: Izz (yaw) is the largest, about Ixx + Iyy for a flat frame.
    assert J[2, 2] > J[1, 1] > J[0, 0]
    # kT from the thesis hover: four rotors at 252 rad/s carry m g.
    assert 4 * v.kT * 252.0**2 == pytest.approx(v.mass_kg * 9.80665, rel=0.01)
    assert 0 < v.kQ < v.kT
    assert set(v.effects) == set(rb.effect_names())
    assert "enroute_qc730" in repr(v) and "mass_kg=3.08" in repr(v)


def test_set_takes_numbers_in_the_preset_unit_or_text_with_a_unit():
    assert rb.load_vehicle("enroute_qc730", set={"body.mass": 3.3}).mass_kg == 3.3
    assert rb.load_vehicle("enroute_qc730", set={"body.mass": "3300 g"}).mass_kg == pytest.approx(3.3, rel=1e-15)
    v = rb.load_vehicle("enroute_qc730", set={"propeller.kT": 1.2e-4})
    assert v.kT == 1.2e-4
    assert v.sets == ["propeller.kT=0.00012"]


def test_effects_switch_on_and_off():
    base = rb.load_vehicle("enroute_qc730")
    assert base.effects["climb_inflow"] is False
    v = rb.load_vehicle("enroute_qc730", effects={"climb_inflow": True, "gyroscopic": "off"})
    assert v.effects["climb_inflow"] is True and v.effects["gyroscopic"] is False
    others = {k: x for k, x in v.effects.items() if k not in ("climb_inflow", "gyroscopic")}
    assert others == {k: x for k, x in base.effects.items() if k not in ("climb_inflow", "gyroscopic")}


def test_a_vehicle_pickles_as_what_it_was_loaded_from():
    v = rb.load_vehicle("enroute_qc730", set={"body.mass": 3.3}, effects={"climb_inflow": True})
    w = pickle.loads(pickle.dumps(v))
    assert (w.name, w.mass_kg, w.kT, w.effects, w.sets) == (v.name, v.mass_kg, v.kT, v.effects, v.sets)
    np.testing.assert_array_equal(w.inertia, v.inertia)


def test_fragment_replaces_preset_values(tmp_path):
    frag = tmp_path / "kT.toml"
    frag.write_text('[propeller]\nkT = { value = 1.5e-4, unit = "N/(rad/s)^2", source = "test" }\n')
    v = rb.load_vehicle("enroute_qc730", fragments=[str(frag)])
    assert v.kT == 1.5e-4
    assert v.fragments == [str(frag)]


def test_every_preset_loads():
    for name in rb.list_presets("vehicles"):
        v = rb.load_vehicle(name)
        assert v.n_rotors >= 4 and v.mass_kg > 0
