"""simulate and trim: maneuvers, zero-order-held inputs, effects, sweeps (serial)."""

import math

import numpy as np
import pytest

import rotorbench as rb

G = 9.80665


@pytest.fixture(scope="module")
def qc730():
    return rb.load_vehicle("enroute_qc730")


def test_open_loop_hover_stays_at_trim(qc730):
    r = rb.simulate(qc730, maneuver="hover", duration=1.0)
    s, c = r.summary, r.columns
    assert not s["diverged"] and s["reason"] == ""
    assert s["rows"] == len(c["t"]) == 1001 and s["steps"] == 10000
    w_trim = s["trim"]["w_rad_s"]
    for i in range(4):
        np.testing.assert_allclose(c[f"w{i + 1}"], w_trim[i], rtol=1e-9)
        np.testing.assert_allclose(c[f"u{i + 1}"], s["trim"]["u"][i], rtol=0)
    # Level at 10 m, at rest: the trimmed thrust carries the weight.
    np.testing.assert_allclose(c["z"], -10.0, atol=1e-9)
    for k in ("vx", "vy", "vz", "p", "q", "r", "phi", "theta", "psi"):
        np.testing.assert_allclose(c[k], 0.0, atol=1e-9)
    assert sum(s["trim"]["thrust_N"]) == pytest.approx(qc730.mass_kg * G, rel=1e-9)
    # Specific force of a hovering body: -g along body z (FRD: up is -z).
    np.testing.assert_allclose(c["az"], -G, rtol=1e-6)


def test_columns_are_those_of_log_csv_v1(qc730):
    r = rb.simulate(qc730, maneuver="roll_doublet", duration=0.1)
    names = ["t"] + [f"{p}{i}" for p in ("u", "w", "T") for i in range(1, 5)] + [
        "qw", "qx", "qy", "qz", "phi", "theta", "psi", "p", "q", "r", "x", "y", "z", "vx", "vy", "vz", "ax", "ay",
        "az", "vbat"]
    assert list(r.columns) == names
    cl = rb.simulate(qc730, maneuver="roll_step_cl", duration=0.1)
    assert list(cl.columns)[-6:] == ["phi_sp", "theta_sp", "psi_sp", "p_sp", "q_sp", "r_sp"]
    q = np.stack([r.columns[k] for k in ("qw", "qx", "qy", "qz")])
    np.testing.assert_allclose(np.linalg.norm(q, axis=0), 1.0, atol=1e-12)


def test_roll_doublet_rolls_right_then_back(qc730):
    r = rb.simulate(qc730, maneuver="roll_doublet")
    phi, t = r.columns["phi"], r.columns["t"]
    assert r.summary["peak_euler_rad"][0] == pytest.approx(np.max(np.abs(phi)))
    assert r.summary["peak_euler_rad"][0] > math.radians(1.0)
    # A roll input leaves pitch and yaw nearly untouched on a symmetric quad.
    assert np.max(np.abs(r.columns["theta"])) < 0.05 * np.max(np.abs(phi))
    assert t[-1] == pytest.approx(r.summary["t_end_s"])


def test_hover_speed_scales_as_the_square_root_of_mass(qc730):
    masses = [2.5, 3.08, 3.6, 4.2]
    runs = rb.sweep(qc730, "hover", {"body.mass": masses}, duration=0.05)
    w = np.array([r.summary["trim"]["w_rad_s"][0] for r in runs])
    np.testing.assert_allclose(w / w[1], np.sqrt(np.array(masses) / 3.08), rtol=1e-6)
    for r in runs:
        np.testing.assert_allclose(r.columns["w1"], r.columns["w1"][0], rtol=1e-9)


def test_climb_inflow_needs_more_speed_in_a_climb(qc730):
    on = rb.load_vehicle("enroute_qc730", effects={"climb_inflow": True})
    # Axial inflow lowers the blade angle of attack: more speed for the same thrust in a climb.
    w_off = rb.trim(qc730, climb_rate_m_s=6.0)["w_rad_s"]
    w_on = rb.trim(on, climb_rate_m_s=6.0)["w_rad_s"]
    assert np.all(w_on > 1.02 * w_off)
    # In hover there is no axial inflow: the effect changes nothing.
    np.testing.assert_allclose(rb.trim(on)["w_rad_s"], rb.trim(qc730)["w_rad_s"], rtol=1e-9)
    r = rb.simulate(on, maneuver="climb_6mps", duration=0.5)
    np.testing.assert_allclose(r.columns["vz"], -6.0, rtol=1e-6)


def test_held_inputs_are_zero_order_and_a_collective_step_climbs(qc730):
    u0 = rb.trim(qc730)["u"]
    t = np.array([0.0, 0.2, 0.5])
    u = np.array([u0, u0 + 0.3, u0 + 0.3])
    r = rb.simulate(qc730, inputs=u, t=t)
    c = r.columns
    assert r.summary["t_end_s"] == pytest.approx(0.5) and not r.summary["diverged"]
    mid0 = (c["t"] > 0.01) & (c["t"] < 0.19)
    mid1 = (c["t"] > 0.21) & (c["t"] < 0.49)
    np.testing.assert_array_equal(c["u1"][mid0], u0[0])
    np.testing.assert_array_equal(c["u1"][mid1], u0[0] + 0.3)
    # Until the step the vehicle holds its hover; after it the rotors speed up and it climbs
    # (NED: z and vz fall), level, since all four inputs rose alike.
    np.testing.assert_allclose(c["z"][mid0], -10.0, atol=1e-9)
    assert c["vz"][-1] < -0.05 and c["z"][-1] < -10.0
    assert c["w1"][-1] > 1.01 * c["w1"][0]
    np.testing.assert_allclose(c["phi"], 0.0, atol=1e-9)
    # row_dt: the same schedule as holds per row.
    r2 = rb.simulate(qc730, inputs=u[:2], row_dt=[0.2, 0.3])
    for k in c:
        np.testing.assert_array_equal(r2.columns[k], c[k])


def test_inputs_outside_the_motor_range_stop_the_run(qc730):
    u = np.full((2, 4), 1e3)
    r = rb.simulate(qc730, inputs=u, t=[0.0, 0.1])
    assert r.summary["diverged"]
    assert r.summary["reason"].startswith("motor 1 input 1000 (voltage) is outside its range")
    assert r.summary["rows"] >= 1


def test_integrators_agree_on_a_doublet(qc730):
    rk4 = rb.simulate(qc730, maneuver="roll_doublet", duration=1.0)
    dp = rb.simulate(qc730, maneuver="roll_doublet", duration=1.0, integrator="dopri5")
    np.testing.assert_allclose(dp.columns["phi"], rk4.columns["phi"], atol=1e-6)
    coarse = rb.simulate(qc730, maneuver="roll_doublet", duration=1.0, dt=1e-3, log_rate=100)
    assert coarse.summary["rows"] == 101 and coarse.summary["steps"] == 1000
    np.testing.assert_allclose(coarse.columns["phi"], rk4.columns["phi"][::10], atol=1e-5)


def test_as_frame_gives_a_dataframe(qc730):
    pd = pytest.importorskip("pandas", reason="pandas is not installed: the as_frame path is not tested")
    r = rb.simulate(qc730, maneuver="hover", duration=0.01, as_frame=True)
    assert isinstance(r.frame, pd.DataFrame) and list(r.frame.columns) == list(r.columns)


def test_the_gil_is_released_while_the_engine_runs(qc730):
    import threading
    import time

    done = threading.Event()
    out = {}

    def fly():
        t0 = time.perf_counter()
        out["r"] = rb.simulate(qc730, maneuver="hover", duration=60.0, log_rate=10)
        out["wall"] = time.perf_counter() - t0
        done.set()

    th = threading.Thread(target=fly)
    th.start()
    # This loop runs only while the other thread does not hold the GIL: were it held through the
    # whole run, one gap between two iterations would last the run's wall time.
    last, gap = time.perf_counter(), 0.0
    while not done.is_set():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    th.join()
    assert out["r"].summary["steps"] == 600000
    assert gap < 0.5 * out["wall"], (gap, out["wall"])
