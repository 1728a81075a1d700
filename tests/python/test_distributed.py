"""rotorbench.distributed on a two-worker LocalCluster: the same results as the serial runs,
in grid order."""

import pickle

import numpy as np
import pytest

distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed (Debian: python3-distributed)")

import rotorbench as rb  # noqa: E402
import rotorbench.distributed as rbd  # noqa: E402
from conftest import run_cli  # noqa: E402


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def _assert_same_runs(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert list(x.columns) == list(y.columns)
        for k in x.columns:
            np.testing.assert_array_equal(x.columns[k], y.columns[k], err_msg=k)
        assert pickle.dumps({k: v for k, v in x.summary.items() if k != "trim"}) == pickle.dumps(
            {k: v for k, v in y.summary.items() if k != "trim"})
        for k in ("w_rad_s", "u", "thrust_N"):
            np.testing.assert_array_equal(x.summary["trim"][k], y.summary["trim"][k])


def test_a_sweep_equals_the_serial_one_in_grid_order(client):
    v = rb.load_vehicle("enroute_qc730")
    grid = {"body.mass": [2.6, 3.08, 3.5, 4.0], "motor.resistance": [0.06, 0.07, 0.08]}
    serial = rb.sweep(v, "roll_doublet", grid, duration=0.2)
    dask = rbd.sweep(client, v, "roll_doublet", grid, duration=0.2, chunk_size=5)
    _assert_same_runs(dask, serial)
    assert len(dask) == 12
    # Grid order: the last key varies fastest; each run carries its own mass.
    points = rb.sweep_points(grid)
    assert points[1] == {"body.mass": 2.6, "motor.resistance": 0.07}
    # Hover speed scales as sqrt(m), whatever the winding resistance.
    w = np.array([r.summary["trim"]["w_rad_s"][0] for r in dask]).reshape(4, 3)
    m = np.array(grid["body.mass"])[:, None]
    np.testing.assert_allclose(w / w[1], np.sqrt(m / 3.08) * np.ones((1, 3)), rtol=1e-6)
    # ... while more resistance needs more voltage for the same speed.
    u = np.array([r.summary["trim"]["u"][0] for r in dask]).reshape(4, 3)
    assert np.all(np.diff(u, axis=1) > 0)


def test_client_argument_of_the_serial_function_and_chunking(client):
    v = rb.load_vehicle("enroute_qc730", effects={"climb_inflow": True})
    grid = {"body.mass": list(np.linspace(2.5, 4.0, 9))}
    a = rb.sweep(v, "hover", grid, client=client, duration=0.05)
    b = rb.sweep(v, "hover", grid, duration=0.05)
    _assert_same_runs(a, b)
    assert rbd.default_chunk_size(1000, 2) == 125  # 1000 short runs are 8 tasks, not 1000


def test_diagnose_fleet_equals_serial_diagnoses(client, tmp_path):
    logs = []
    for name, man in (("roll", "roll_doublet"), ("pitch", "pitch_doublet")):
        out = tmp_path / f"{name}.csv"
        code, _, err = run_cli("run", "--vehicle", "enroute_qc730", "--maneuver", man, "--log-rate", "200",
                               "--set", "body.inertia=[0.09, 0.11, 0.18]", "--out", out)
        assert code == 0, err
        logs.append(str(out))
    v = rb.load_vehicle("enroute_qc730")
    fleet = rbd.diagnose_fleet(client, v, logs, split=0.6)
    serial = rbd.diagnose_fleet(None, v, logs, split=0.6)
    for a, b in zip(fleet, serial):
        a.pop("seconds"), b.pop("seconds")
        assert a == b
    assert [r["train_logs"] for r in fleet] == [[f] for f in logs]
    # A group of logs is one diagnosis: the roll log trains, the pitch log is held out.
    [pair] = rbd.diagnose_fleet(client, v, [logs[:1]], holdout=[logs[1:]])
    assert pair["holdout_logs"] == logs[1:] and pair["split"].startswith("by flight")
