"""BatchSim: N vehicles stepped together equal N runs of the engine through a structurally other
path (rotorbench.simulate, the Simulation class with held inputs), the state is a writable view of
the C++ storage, and errors and divergence say what happened."""

import numpy as np
import pytest

import rotorbench as rb

G = 9.80665


def test_a_batch_equals_separate_simulate_runs():
    # Three vehicles with their own masses and one with rate damping, inputs a few percent off
    # trim and different per rotor: after 0.2 s each one is where simulate() puts it, to the bit
    # (the same RK4 steps of the same derivative from the same trim).
    vs = [rb.load_vehicle("enroute_qc730", set={"body.mass": m}) for m in (2.9, 3.2, 3.5)]
    vs.append(rb.load_vehicle("crazyflie21_brushed", effects={"rate_damping": True}))
    b = rb.BatchSim(vs, dt=1e-4, threads=2)
    assert len(b) == 4 and b.n_inputs == 4
    rng = np.random.default_rng(3)
    u = b.trim_inputs * rng.uniform(0.97, 1.03, size=(4, 4))
    assert b.step(u, 2000) == 0
    for i, v in enumerate(vs):
        r = rb.simulate(v, inputs=np.vstack([u[i], u[i]]), t=[0.0, 0.2], dt=1e-4, log_rate=10.0)
        c = r.columns
        assert not r.summary["diverged"], r.summary["reason"]
        got = np.concatenate([b.p_W[i], b.v_W[i], b.q_WB[i], b.w[i]])
        want = np.array([c[k][-1] for k in ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz",
                                            "w1", "w2", "w3", "w4")])
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(b.omega_B[i], [c["p"][-1], c["q"][-1], c["r"][-1]])
    np.testing.assert_array_equal(b.steps, [2000] * 4)
    np.testing.assert_allclose(b.time, 0.2, rtol=1e-12)


def test_hover_speeds_scale_as_the_square_root_of_mass():
    # T = kT w^2 = m g: the trims of a mass sweep give w proportional to sqrt(m), and holding them
    # keeps every vehicle in place.
    masses = np.linspace(2.0, 4.0, 33)
    b = rb.BatchSim([rb.load_vehicle("iris", set={"body.mass": m}) for m in masses], dt=1e-3, threads=1)
    b.step(b.trim_inputs, 500)
    w = b.w[:, 0]
    np.testing.assert_allclose(w / w[0], np.sqrt(masses / masses[0]), rtol=1e-6)
    np.testing.assert_allclose(b.p_W[:, 2], -10.0, atol=1e-6)
    assert b.vectorised_count == 33


def test_the_state_is_a_view_of_the_batch_and_writing_it_moves_the_vehicles():
    b = rb.BatchSim([rb.load_vehicle("iris")] * 20, dt=1e-3)
    s = b.state
    assert s.shape == (20, 32) and not s.flags["OWNDATA"]
    assert rb.BatchSim.state_columns[8:12] == ["q_WB_w", "q_WB_x", "q_WB_y", "q_WB_z"]
    b.v_W[5] = [3.0, 0.0, 0.0]  # 3 m/s north, nothing else: it coasts 0.3 m in 0.1 s
    b.step(b.trim_inputs, 100)
    assert b.p_W[5, 0] == pytest.approx(0.3, abs=1e-9)
    assert b.p_W[4, 0] == 0.0
    assert s[5, 0] == b.p_W[5, 0]  # the same memory


def test_a_diverging_vehicle_stops_with_a_reason_and_the_others_go_on():
    v = rb.load_vehicle("enroute_qc730")
    b = rb.BatchSim([v] * 9, dt=1e-4)
    u = b.trim_inputs.copy()
    u[2, :2] = 0.0  # two rotors off: it rolls until the ground stops it
    n = b.step(u, 40000)
    assert n == 1 and list(b.diverged) == [i == 2 for i in range(9)]
    assert "hit the ground" in b.reasons[2] or "body rate" in b.reasons[2], b.reasons[2]
    assert b.steps[2] < 40000 and all(b.steps[i] == 40000 for i in range(9) if i != 2)


def test_bad_inputs_are_refused_with_one_line():
    b = rb.BatchSim([rb.load_vehicle("crazyflie21_brushed")] * 3)
    with pytest.raises(ValueError, match=r"inputs: an array of shape \(3, 4\) expected"):
        b.step(np.zeros((2, 4)), 1)
    u = b.trim_inputs.copy()
    u[1, 2] = -5.0
    with pytest.raises(ValueError, match=r"vehicle 1 \(crazyflie21_brushed\): motor 3 input -5"):
        b.step(u, 1)
    assert list(b.steps) == [0, 0, 0]
    with pytest.raises(ValueError, match="isa"):
        rb.BatchSim([rb.load_vehicle("iris")], isa="sse9")
    with pytest.raises(ValueError, match="dt must be positive"):
        rb.BatchSim([rb.load_vehicle("iris")], dt=0.0)


def test_preset_names_stand_for_vehicles():
    b = rb.BatchSim(["iris", rb.load_vehicle("iris")], dt=1e-3, threads=1)
    b.step(b.trim_inputs, 10)
    np.testing.assert_array_equal(b.state[0], b.state[1])


def test_vehicles_outside_the_kernel_say_why():
    b = rb.BatchSim([rb.load_vehicle("iris", effects={"body_drag": True})] + [rb.load_vehicle("iris")] * 3)
    assert b.vectorised_count == 0
    assert "lean path" in b.scalar_reasons[0] and "shares its block" in b.scalar_reasons[1]
    b.step(b.trim_inputs, 10)
    assert not any(b.diverged)
