"""read_log: Log CSV v1 written by the CLI round-trips; mapped CSV and autopilot logs."""

import numpy as np
import pytest

import rotorbench as rb
from conftest import data_path, run_cli


def test_a_cli_log_reads_back_as_simulate_flew_it(tmp_path):
    out = tmp_path / "roll.csv"
    code, _, err = run_cli("run", "--vehicle", "enroute_qc730", "--maneuver", "roll_doublet", "--duration", "1.0",
                           "--out", out)
    assert code == 0, err
    log = rb.read_log(out)
    sim = rb.simulate("enroute_qc730", maneuver="roll_doublet", duration=1.0)
    assert list(log["columns"]) == list(sim.columns)
    assert log["rows"] == sim.summary["rows"] == 1001
    assert log["rate"] == pytest.approx(1000.0)
    assert log["duration_s"] == pytest.approx(1.0)
    assert log["meta"]["vehicle"] == "enroute_qc730" and log["meta"]["maneuver"] == "roll_doublet"
    for k, x in sim.columns.items():
        # The file holds 6 to 9 significant digits (%.6g .. %.9g; t as %.6f).
        np.testing.assert_allclose(log["columns"][k], x, rtol=2e-6, atol=1e-9, err_msg=k)


def test_a_mapped_csv_is_converted_to_si_and_ned():
    path = data_path("thesis_doublets/roll.csv", "thesis doublets, yibochallinger/quadcoptersimulator")
    log = rb.read_log(path, mapping="thesis_doublets")
    c = log["columns"]
    assert log["mapping"].endswith("thesis_doublets.toml")
    for k in ("t", "p", "q", "r"):
        assert k in c and len(c[k]) == log["rows"]
    # A roll doublet: the roll rate dominates the body rates (rad/s, not deg/s).
    assert np.nanmax(np.abs(c["p"])) > 2 * np.nanmax(np.abs(c["q"]))
    assert np.nanmax(np.abs(c["p"])) < 10.0
    assert np.all(np.diff(c["t"]) > 0)


def _same_as_log_convert(path, tmp_path, *extra):
    """read_log of an autopilot log equals what `rotorbench log convert` writes of it."""
    out = tmp_path / "converted.csv"
    code, _, err = run_cli("log", "convert", path, "--out", out, *extra)
    assert code == 0, err
    conv = rb.read_log(out)
    return conv


def test_px4_ulog_through_the_built_in_map(tmp_path):
    path = data_path("logs/ulog/px4_real_quad_uavcan_esc_status.ulg", "PX4 logs, logs/PROVENANCE.tsv")
    log = rb.read_log(path)
    c = log["columns"]
    assert log["rows"] > 1000 and log["rate"] == pytest.approx(31.25, rel=1e-3)
    assert log["log_params"]
    # Measured rotor speeds (esc_status) in rad/s, and q_WB of unit norm where present.
    assert "w1" in c and 100 < np.nanmax(c["w1"]) < 3000
    q = np.stack([c[k] for k in ("qw", "qx", "qy", "qz")])
    ok = np.all(np.isfinite(q), axis=0)
    assert ok.sum() > 100
    np.testing.assert_allclose(np.linalg.norm(q[:, ok], axis=0), 1.0, atol=1e-3)
    conv = _same_as_log_convert(path, tmp_path)
    assert conv["rows"] == log["rows"]
    for k in ("t", "p", "q", "r", "w1", "qw"):
        np.testing.assert_allclose(conv["columns"][k], c[k], rtol=1e-5, atol=1e-6, err_msg=k)


def test_ardupilot_and_betaflight_logs(tmp_path):
    bin_path = data_path("logs/ardupilot/arducopter462_real_pixhawk4_first80KiB.bin", "ArduPilot logs")
    bbl_path = data_path("logs/blackbox/bf429_real_mambaf722_3sessions_btfl_002.bbl", "Betaflight logs")
    ap = rb.read_log(bin_path)
    assert ap["rows"] >= 10 and {"p", "q", "r"} <= set(ap["columns"])
    s1 = rb.read_log(bbl_path, session=1)
    s2 = rb.read_log(bbl_path, session=2)
    assert s1["rows"] > 100 and s2["rows"] > 10
    assert s1["rows"] != s2["rows"]
    conv = _same_as_log_convert(bbl_path, tmp_path, "--session", "1")
    assert conv["rows"] == s1["rows"]
    for k in ("t", "p", "q", "r", "thr1"):
        np.testing.assert_allclose(conv["columns"][k], s1["columns"][k], rtol=1e-5, atol=1e-6, err_msg=k)
