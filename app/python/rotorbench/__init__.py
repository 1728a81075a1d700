"""Rotorbench from Python: the multirotor flight-dynamics engine behind the `rotorbench` command.

Units are SI throughout; the world frame is North-East-Down, the body frame
Forward-Right-Down, and the attitude q_WB a unit quaternion, scalar first (qw, qx, qy, qz).
Log columns carry the names of Log CSV v1 (core/io/README.md): t, u1..uN (or thr1..thrN ...),
w1..wN, T1..TN, qw..qz, phi, theta, psi, p, q, r, x, y, z, vx, vy, vz, ax, ay, az, vbat.

Errors are exceptions whose text is the line `rotorbench` prints after "error: ":
InputError (a ValueError with .file, .line, .key) for bad input, ValueError for a value the
engine refuses, RuntimeError for a failure such as a trim that does not converge.
See app/python/README.md.
"""

import itertools
import json
import os
from dataclasses import dataclass, field

import numpy as np

from . import _rotorbench as _rb
from ._rotorbench import (  # noqa: F401  (re-exported API)
    InputError,
    Vehicle,
    effect_names,
    identify_bifilar,
    identify_component_inertia,
    identify_prop,
    identify_step,
    identify_step_from_times,
    identify_throttle,
    identify_thrust,
    list_presets,
    presets_dir,
    trim,
)

__all__ = [
    "BatchSim", "InputError", "Vehicle", "SimResult", "load_vehicle", "simulate", "read_log", "diagnose", "sweep",
    "sweep_points", "trim", "list_presets", "presets_dir", "effect_names", "identify_thrust",
    "identify_throttle", "identify_step", "identify_step_from_times", "identify_bifilar",
    "identify_component_inertia", "identify_prop",
]


def _format_value(v):
    """A Python value as the text `--set key=value` takes: true/false, numbers round-tripping
    exactly, "[a, b, c]" for vectors, strings as they are ("3300 g" carries a unit)."""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_format_value(x) for x in v) + "]"
    return str(v)


def _absolute_if_file(p):
    # A file given relative to this process's directory still names the same file on a Dask
    # worker started elsewhere; a preset name is left to the engine's preset lookup.
    return os.path.abspath(p) if os.path.isfile(p) else p


def _input_error(file, line, key, what):
    # The same one line as rb::InputError::format.
    text = file + (f":{line}" if line > 0 else "") + ": " + (f"{key}: " if key else "") + what
    e = InputError(text)
    e.file, e.line, e.key = file, line, key
    return e


def _effect_switch(name, value):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if value in ("on", "off"):
        return value == "on"
    raise _input_error("--effect", 0, str(name), "expected NAME=on or NAME=off")


def load_vehicle(name_or_path, set=None, effects=None, fragments=None):
    """Load a vehicle preset (name under presets/vehicles/, or a TOML file), as
    `rotorbench run --vehicle ... --fragment F --set key=value --effect NAME=on|off`.

    set: {"body.mass": 3.3, "body.mass": "3300 g", ...}: dotted preset keys to values (a number
    in the preset's unit, or a string "value unit"), applied after the fragments.
    effects: {"climb_inflow": True, ...} switched after loading (True/False or "on"/"off").
    fragments: preset fragments (`rotorbench identify` output) merged over the preset in order.
    """
    sets = [f"{k}={_format_value(v)}" for k, v in (set or {}).items()]
    switches = [(str(k), _effect_switch(k, v)) for k, v in (effects or {}).items()]
    frags = [os.path.abspath(f) for f in (fragments or [])]
    return _rb._load_vehicle(_absolute_if_file(str(name_or_path)), sets, switches, frags)


def _vehicle(v):
    return v if isinstance(v, Vehicle) else load_vehicle(v)


class BatchSim(_rb.BatchSim):
    """N vehicles (Vehicle objects or preset names) stepped together by fixed RK4 steps in C++
    (core/batch): BatchSim(vehicles, dt=1e-4, threads=0, isa="auto", max_body_rate=200.0,
    altitude=10.0). Every vehicle starts at its own hover trim at `altitude` m; step(inputs,
    n_steps) holds an (N, n_inputs) array for n_steps steps without the GIL; `state` and its
    blocks (p_W, v_W, q_WB, omega_B, w) are views of the C++ storage. See app/python/README.md."""

    def __init__(self, vehicles, dt=1e-4, threads=0, isa="auto", max_body_rate=200.0, altitude=10.0):
        super().__init__([_vehicle(v) for v in vehicles], float(dt), int(threads), str(isa), float(max_body_rate),
                         float(altitude))


@dataclass
class SimResult:
    """A run: `columns` maps Log CSV v1 column names to arrays (the rows `rotorbench run --out`
    writes, in full double precision); `summary` holds diverged, reason, steps, rows, t_end_s,
    peaks, rotor speed range, climb rate at the end, saturation time, closed-loop step metrics
    and the trim the run started from; `frame` is a pandas DataFrame of the columns when asked
    for (as_frame=True)."""

    columns: dict
    summary: dict
    frame: object = field(default=None, repr=False)

    def __repr__(self):
        s = self.summary
        state = f"DIVERGED: {s['reason']}" if s["diverged"] else "ok"
        return (f"SimResult({s['vehicle']}, {s['maneuver']}, {s['rows']} rows, {s['t_end_s']:.3f} s, {state}, "
                f"columns={list(self.columns)})")


def _frame(columns):
    try:
        import pandas
    except ImportError as e:
        raise ImportError("as_frame=True needs pandas, which is not installed") from e
    return pandas.DataFrame(columns)


def simulate(vehicle, maneuver=None, inputs=None, t=None, row_dt=None, dt=1e-4, integrator="rk4", duration=0.0,
             log_rate=1000.0, as_frame=False):
    """Fly a vehicle (a Vehicle, or a preset name) and return a SimResult.

    Either maneuver= (a preset name under presets/maneuvers/ or a TOML file), as `rotorbench run`,
    or inputs=: an (n_rows, n_rotors) array in the vehicle's input unit (Vehicle.input_kind:
    voltage V, throttle 0..1, duty 0..1, commanded speed rad/s or thrust N), flown open loop from
    hover trim at 10 m through the engine's replay path (Simulation::setManualInputs). Row k is
    held (zero-order) from t[k] until t[k + 1] and the run ends at t[-1] (time in the log starts
    at 0 = t[0]); or give row_dt instead of t: row k is held for row_dt[k] seconds, the run lasts
    sum(row_dt). An input outside the motor's range ends the run as diverged, never clamped.

    dt: integration step [s]; integrator: rk4, euler or dopri5; duration: simulated time [s]
    (0: the maneuver's); log_rate: rows per simulated second [Hz]. A diverging run is not an
    exception: summary["diverged"] and summary["reason"] say so, and the log so far is returned.
    """
    v = _vehicle(vehicle)
    if (maneuver is None) == (inputs is None):
        raise ValueError("simulate: give either maneuver= or inputs=")
    if maneuver is not None:
        out = _rb._simulate_maneuver(v, str(maneuver), float(dt), str(integrator), float(duration), float(log_rate))
    else:
        u = np.asarray(inputs, dtype=float)
        if (t is None) == (row_dt is None):
            raise ValueError("simulate: inputs= needs either t= (one time per row) or row_dt= (a hold per row)")
        if row_dt is not None:
            hold = np.broadcast_to(np.asarray(row_dt, dtype=float), (u.shape[0],))
            if not np.all(hold > 0):
                raise ValueError("row_dt: every hold must be > 0 s")
            # The last row is held for its own row_dt: one more row at the end time closes it.
            t = np.concatenate([[0.0], np.cumsum(hold)])
            u = np.vstack([u, u[-1:]]) if u.ndim == 2 and u.shape[0] > 0 else u
        if duration:
            raise ValueError("simulate: duration= applies to maneuvers; inputs= run for their time vector")
        out = _rb._simulate_inputs(v, u, np.asarray(t, dtype=float), float(dt), str(integrator), float(log_rate))
    r = SimResult(out["columns"], out["summary"])
    if as_frame:
        r.frame = _frame(r.columns)
    return r


def read_log(path, mapping=None, session=None, vehicle=None, as_frame=False):
    """Read any log Rotorbench reads, by content: Log CSV v1, a CSV through a mapping
    (presets/logs/ name or file; required for CSVs that are not Log CSV v1), a PX4 ULog, an
    ArduPilot DataFlash .bin or a Betaflight blackbox (session: 1-based; mapping optional).
    vehicle: the preset whose rotor positions fix the motor order of an autopilot log.

    Returns a dict: columns (name -> array, SI, NED/FRD, NaN = missing), file, mapping, vehicle,
    notes (the conversions and assumptions made), log_params (what an autopilot log says about
    the vehicle), meta, ignored_columns, rows, source_rows, dropped_rows, duration_s, rate [Hz]
    (median); and frame (pandas) when as_frame=True.
    """
    if isinstance(vehicle, Vehicle):
        vehicle = vehicle.source
    out = _rb._read_log(str(path), mapping or "", int(session or 0), vehicle or "")
    if as_frame:
        out["frame"] = _frame(out["columns"])
    return out


def diagnose(vehicle, logs, holdout=None, mapping=None, fragments=None, split=0.7, smoothing_s=0.05, window_s=0.5):
    """Where the model departs from real logs, which effect explains it, and how far the gap
    shrinks on held-out data, as `rotorbench diagnose --json`: the report (schema
    "rotorbench-diagnosis/1", core/diagnose/README.md) as a dict.

    logs: training logs; holdout: held-out logs (none: each log is split by time, the first
    `split` share trains); mapping: for CSV logs (presets/logs/); fragments: merged over the
    vehicle (with the vehicle's own fragments, overrides and effects kept).
    """
    v = _vehicle(vehicle)
    if fragments:
        v = _rb._load_vehicle(v.source, list(v.sets), list(v.effect_switches),
                              list(v.fragments) + [os.path.abspath(f) for f in fragments])
    logs = [logs] if isinstance(logs, (str, os.PathLike)) else list(logs)
    held = [holdout] if isinstance(holdout, (str, os.PathLike)) else list(holdout or [])
    text = _rb._diagnose_json(v, [str(f) for f in logs], [str(f) for f in held], mapping or "", float(split),
                              float(smoothing_s), float(window_s))
    return json.loads(text)


def sweep_points(grid):
    """The cartesian product of a grid {dotted.key: [values]} as a list of {key: value} dicts, in
    order: the last key varies fastest (as nested loops over the keys in the dict's order)."""
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(list(grid[k]) for k in keys))]


def _sweep_one(vehicle, maneuver, point, sim_kw):
    v = vehicle
    sets = dict(item.split("=", 1) for item in v.sets)
    sets.update({k: _format_value(x) for k, x in point.items()})
    run_v = _rb._load_vehicle(v.source, [f"{k}={x}" for k, x in sets.items()], list(v.effect_switches),
                              list(v.fragments))
    return simulate(run_v, maneuver=maneuver, **sim_kw)


def _sweep_chunk(vehicle, maneuver, points, sim_kw):
    return [_sweep_one(vehicle, maneuver, p, sim_kw) for p in points]


def sweep(vehicle, maneuver, grid, client=None, chunk_size=None, **sim_kw):
    """Run one simulate() per point of the grid {dotted.key: [values]} (cartesian product, see
    sweep_points), each with those `set` overrides on top of the vehicle's own, and return the
    SimResults in grid order. client=None runs them here, one after the other; a
    dask.distributed.Client maps them over its workers in chunks (rotorbench.distributed.sweep),
    with results identical to the serial ones. sim_kw: simulate()'s dt, integrator, duration,
    log_rate."""
    if client is not None:
        from . import distributed

        return distributed.sweep(client, vehicle, maneuver, grid, chunk_size=chunk_size, **sim_kw)
    return _sweep_chunk(_vehicle(vehicle), maneuver, sweep_points(grid), sim_kw)
