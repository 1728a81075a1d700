"""The identification tools recover known parameters from synthetic rig files they write."""

import math

import numpy as np
import pytest

import rotorbench as rb
from conftest import SOURCE_DIR, data_path

RAD_PER_RPM = 2 * math.pi / 60
N_PER_GF = 9.80665e-3


def _estimate(result, label):
    [e] = [e for e in result["estimates"] if e["label"] == label]
    return e


def _crazyflie_ramp(path, kT, sd_g, rng, rows=200):
    # Crazyflie stand format: the whole vehicle on the stand, thrust in g, pwm 0..65535, four
    # rotor speeds in rpm, T = kT sum w^2, a -1.2 g tare on the rows at zero pwm.
    lines = ["weight[g],pwm,vbat[V],rpm1,rpm2,rpm3,rpm4"]
    tare = -1.2
    for _ in range(10):
        lines.append(f"{tare + rng.normal(0, sd_g):.10g},0,4.0,0,0,0,0")
    for _ in range(rows):
        u = rng.uniform(8000, 65000)
        rpm = (4000 + 0.3 * u) * rng.uniform(0.97, 1.03, 4)
        thrust_g = kT * np.sum((rpm * RAD_PER_RPM) ** 2) / N_PER_GF + tare + rng.normal(0, sd_g)
        lines.append(f"{thrust_g:.10g},{u:.10g},3.8," + ",".join(f"{r:.10g}" for r in rpm))
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_thrust_stand_recovers_kT_and_its_fragment_loads(tmp_path):
    kT = 2.0e-8
    f = _crazyflie_ramp(tmp_path / "ramp.csv", kT, 1.0, np.random.default_rng(7))
    r = rb.identify_thrust([f], diameter_m=0.045)
    e = _estimate(r, "kT")
    assert e["key"] == "propeller.kT" and e["unit"] == "N/(rad/s)^2"
    assert abs(e["value"] - kT) < 3 * e["sigma"] and e["sigma"] < 0.01 * kT
    assert r["tool"] == "thrust" and r["inputs"] == [f]
    # CT = 4 pi^2 kT / (rho d^4) (seed 004 §3.1).
    ct = _estimate(r, "CT")
    assert ct["value"] == pytest.approx(4 * math.pi**2 * e["value"] / (1.225 * 0.045**4), rel=1e-9)
    frag = tmp_path / "kT.toml"
    frag.write_text(r["fragment"])
    v = rb.load_vehicle("crazyflie21_brushed", fragments=[str(frag)])
    assert v.kT == pytest.approx(e["value"], rel=1e-6)


def test_throttle_map_seed001(tmp_path):
    CR, b = 107.65, 1302.7  # rpm per % throttle, rpm (seed 001 §3.4)
    rng = np.random.default_rng(1)
    lines = ["ESC signal (us),Motor Optical Speed (RPM)", "1000,0"]
    for k in range(60):
        us = 1050.0 + 15.0 * k
        lines.append(f"{us},{CR * (us - 1000) / 10 + b + rng.normal(0, 40):.10g}")
    f = tmp_path / "map.csv"
    f.write_text("\n".join(lines) + "\n")
    r = rb.identify_throttle([str(f)])
    cr, bb = _estimate(r, "CR"), _estimate(r, "b")
    assert abs(cr["value"] - CR) < 3 * cr["sigma"] and abs(bb["value"] - b) < 3 * bb["sigma"]
    g = _estimate(r, "throttle gain")
    assert g["key"] == "motor.throttle_gain"
    # Per unit throttle in rad/s: 100 % of CR rpm/%.
    assert g["value"] == pytest.approx(100 * cr["value"] * RAD_PER_RPM, rel=1e-9)


def test_step_response_time_constant(tmp_path):
    tau, t0, w0, w1 = 0.07, 25.385, 5608.7, 6685.2
    rng = np.random.default_rng(3)
    t = 25.0 + 0.005 * np.arange(201)
    since = t - t0
    w = w0 + np.where(since > 0, (w1 - w0) * (1 - np.exp(-np.clip(since, 0, None) / tau)), 0.0)
    w += rng.normal(0, 15.0, t.size)
    cmd = np.where(t >= t0 - 1e-9, 50, 40)
    f = tmp_path / "step.csv"
    f.write_text("time_s,throttle,rpm\n" + "".join(f"{a:.4f},{c},{b:.3f}\n" for a, c, b in zip(t, cmd, w)))
    r = rb.identify_step(str(f))
    fit = [e for e in r["estimates"] if e["key"] == "motor.tau_up"]
    assert fit and all(abs(e["value"] - tau) < 0.01 for e in fit)
    with_sigma = [e for e in fit if e["sigma"] is not None]
    assert with_sigma and abs(with_sigma[0]["value"] - tau) < 4 * with_sigma[0]["sigma"]


def test_step_hand_method_and_its_error():
    r = rb.identify_step_from_times(25.385, 25.455)
    [e] = r["estimates"]
    assert e["key"] == "motor.tau_up" and e["value"] == pytest.approx(0.070, abs=1e-12) and e["sigma"] is None
    with pytest.raises(rb.InputError, match="T63"):
        rb.identify_step_from_times(25.455, 25.385)


def test_bifilar_reproduces_the_thesis_inertia_of_the_preset():
    r = rb.identify_bifilar(f"{SOURCE_DIR}/presets/rigs/thesis_bifilar.toml")
    e = _estimate(r, "body.inertia")
    J = np.diag(rb.load_vehicle("enroute_qc730").inertia)
    np.testing.assert_allclose(e["value"], J, rtol=0.005)
    assert all(s > 0 for s in e["sigma"])


def test_component_build_up_is_about_the_centre_of_mass():
    r = rb.identify_component_inertia(f"{SOURCE_DIR}/presets/rigs/seed001_components.toml")
    origin = np.array(_estimate(r, "J about origin")["value"])
    com = np.array(_estimate(r, "centre of mass")["value"])
    mass = _estimate(r, "mass")["value"]
    J = np.array(_estimate(r, "body.inertia")["value"])
    # Parallel-axis theorem: J_origin = J_cg + m (|r|^2 1 - r r^T), diagonal here.
    np.testing.assert_allclose(origin, J + mass * (com @ com - com**2), rtol=1e-12)
    assert any("does not follow from the inputs" in n for n in r["notes"])


def test_prop_database_static_coefficients():
    db = data_path("uiuc_propdb", "UIUC Propeller Data Site volumes 1-3")
    r = rb.identify_prop(db, name="apcsf 10x4.7", rpm=4000)
    kT, ct = _estimate(r, "kT"), [e for e in r["estimates"] if e["label"].startswith("CT")][0]
    d = 10 * 0.0254
    assert kT["key"] == "propeller.kT"
    assert kT["value"] == pytest.approx(ct["value"] * 1.225 * d**4 / (4 * math.pi**2), rel=0.01)
