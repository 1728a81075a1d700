"""Rotorbench runs mapped over a Dask cluster (dask.distributed): parameter sweeps and one
diagnosis per log, with results identical to the serial ones and in the same order.

    from dask.distributed import Client, LocalCluster
    import rotorbench, rotorbench.distributed as rbd
    client = Client(LocalCluster(n_workers=2, threads_per_worker=1))   # or Client("tcp://host:8786")
    runs = rbd.sweep(client, rotorbench.load_vehicle("enroute_qc730"), "hover",
                     {"body.mass": [2.8, 3.08, 3.4]}, duration=0.5)

Every worker needs the same rotorbench module, presets and fragment files (paths are sent, not
contents): a Vehicle travels as what it was loaded from and is rebuilt on the worker.
"""

import math

from . import _sweep_chunk, _vehicle, diagnose, sweep_points

__all__ = ["sweep", "diagnose_fleet", "default_chunk_size"]


def default_chunk_size(n_runs, n_workers):
    """Runs per task: about four tasks per worker, so that 1000 short runs are a few dozen tasks
    (the scheduler's per-task cost stays small against the runs) while the load still balances."""
    return max(1, math.ceil(n_runs / (4 * max(1, n_workers))))


def _n_workers(client):
    try:
        return max(1, len(client.scheduler_info().get("workers", {})))
    except Exception:  # a client not connected yet: one chunk per four runs is still fine
        return 1


def sweep(client, vehicle, maneuver, grid, chunk_size=None, **sim_kw):
    """rotorbench.sweep over `client`: the grid's points (sweep_points order) cut into chunks of
    chunk_size runs (default_chunk_size), one task per chunk, results gathered in grid order.
    sim_kw: simulate()'s dt, integrator, duration, log_rate."""
    v = _vehicle(vehicle)
    points = sweep_points(grid)
    if not points:
        return []
    size = int(chunk_size or default_chunk_size(len(points), _n_workers(client)))
    chunks = [points[i:i + size] for i in range(0, len(points), size)]
    # A Vehicle pickles as what it was loaded from (a few names), so it travels with each task:
    # no scatter, which would also fail on a cluster whose workers have not connected yet.
    futures = [client.submit(_sweep_chunk, v, maneuver, c, sim_kw, pure=False) for c in chunks]
    out = []
    for part in client.gather(futures):
        out.extend(part)
    return out


def diagnose_fleet(client, vehicle, logs, holdout=None, **diagnose_kw):
    """One rotorbench.diagnose per entry of `logs`, mapped over `client` (client=None: here, one
    after the other). An entry is a log path (split by time) or a list of paths diagnosed
    together; holdout, if given, is one held-out entry per log entry. diagnose_kw: diagnose()'s
    mapping, fragments, split, smoothing_s, window_s. Returns the reports in the order of `logs`."""
    v = _vehicle(vehicle)
    held = list(holdout) if holdout is not None else [None] * len(logs)
    if len(held) != len(logs):
        raise ValueError(f"diagnose_fleet: {len(logs)} log entries but {len(held)} holdout entries")
    if client is None:
        return [diagnose(v, lg, holdout=h, **diagnose_kw) for lg, h in zip(logs, held)]
    futures = [client.submit(diagnose, v, lg, holdout=h, pure=False, **diagnose_kw) for lg, h in zip(logs, held)]
    return client.gather(futures)
