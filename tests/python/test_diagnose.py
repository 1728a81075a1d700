"""diagnose: the JSON report's structure and the nominal gap, on logs the engine flies and on
the thesis doublets."""

import json

import pytest

import rotorbench as rb
from conftest import data_path, run_cli


def _fly(tmp_path, name, *args):
    out = tmp_path / f"{name}.csv"
    code, _, err = run_cli("run", "--vehicle", "enroute_qc730", "--out", out, *args)
    assert code == 0, err
    return str(out)


def _gap(report):
    # nrmse is null (NaN) for a channel that does not move in the held-out log.
    return {c["channel"]: c["before"]["nrmse"] for c in report["nominal"] if c["before"]["nrmse"] is not None}


def test_a_heavier_vehicle_than_the_model_leaves_a_gap(tmp_path):
    args = ("--maneuver", "roll_doublet", "--log-rate", "200")
    same = [_fly(tmp_path, "same_roll", *args), _fly(tmp_path, "same_pitch", "--maneuver", "pitch_doublet", "--log-rate", "200")]
    heavy = [_fly(tmp_path, "heavy_roll", *args, "--set", "body.inertia=[0.095, 0.12, 0.2]"),
             _fly(tmp_path, "heavy_pitch", "--maneuver", "pitch_doublet", "--log-rate", "200",
                  "--set", "body.inertia=[0.095, 0.12, 0.2]")]
    v = rb.load_vehicle("enroute_qc730")
    r_same = rb.diagnose(v, same[:1], holdout=same[1:])
    r_heavy = rb.diagnose(v, heavy[:1], holdout=heavy[1:])
    for r in (r_same, r_heavy):
        assert r["schema"] == "rotorbench-diagnosis/1" and r["vehicle"] == "enroute_qc730"
        assert r["split"].startswith("by flight")
        assert {"nominal", "ranked", "combined", "summary", "dominant_channel"} <= set(r)
    # The model that flew the logs explains their pitch response (held out); 30 % more inertia
    # leaves a gap in the pitch acceleration, rate and angle. (az barely moves in a doublet: its
    # nrmse is the same in both and says nothing.)
    pitch = ("qdot", "q", "theta")
    assert max(_gap(r_same)[c] for c in pitch) < 0.01
    assert min(_gap(r_heavy)[c] for c in pitch) > 0.1


def test_thesis_doublets_as_the_cli_reports_them(tmp_path):
    roll = data_path("thesis_doublets/roll.csv", "thesis doublets, yibochallinger/quadcoptersimulator")
    pitch = data_path("thesis_doublets/pitch.csv", "thesis doublets, yibochallinger/quadcoptersimulator")
    r = rb.diagnose("enroute_qc730", [roll], holdout=[pitch], mapping="thesis_doublets")
    out = tmp_path / "cli.json"
    code, _, err = run_cli("diagnose", "--vehicle", "enroute_qc730", "--mapping", "thesis_doublets", "--log", roll,
                           "--holdout", pitch, "--json", out)
    assert code == 0, err
    cli = json.loads(out.read_text())
    r.pop("seconds"), cli.pop("seconds")
    assert r == cli
    assert _gap(r)["pdot"] > 0.5  # the thesis model's known roll-acceleration gap


def test_split_by_time_without_holdout(tmp_path):
    log = _fly(tmp_path, "roll", "--maneuver", "roll_doublet", "--log-rate", "200")
    r = rb.diagnose("enroute_qc730", log, split=0.6)
    assert r["split"].startswith("by time: the first 60 %")
    with pytest.raises(rb.InputError, match="--split"):
        rb.diagnose("enroute_qc730", log, split=0.99)
