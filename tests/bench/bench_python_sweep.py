"""A 1000-run sweep serial against rotorbench.distributed on a two-worker LocalCluster.

    PYTHONPATH=build/python /usr/bin/python3 tests/bench/bench_python_sweep.py [--runs N]

Each run is the 3 s open-loop roll doublet preset on enroute_qc730 (30,000 RK4 steps, about 5 ms),
logged at 10 Hz: a sweep's results are read for their summary and a coarse trace, and what the
workers ship back (pickled logs) is the one cost the serial run does not have. The grid sweeps
mass x motor resistance.
Cluster start-up is excluded, and each side runs a warm-up sweep first (presets in the page cache,
the workers' imports done). Prints both wall times and the ratio Dask / serial (target < 0.6 on
two cores), and checks that both give the same results.
"""

import argparse
import time

import numpy as np

import rotorbench as rb
import rotorbench.distributed as rbd


def grid(n):
    # n runs: masses x resistances with 10 resistances.
    k = max(1, n // 10)
    return {"body.mass": list(np.linspace(2.6, 3.6, k)), "motor.resistance": list(np.linspace(0.06, 0.08, 10))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    v = rb.load_vehicle("enroute_qc730")
    kw = dict(log_rate=10.0)
    g, warm = grid(args.runs), grid(20)
    n = len(rb.sweep_points(g))

    rb.sweep(v, "roll_doublet", warm, **kw)
    t0 = time.perf_counter()
    serial = rb.sweep(v, "roll_doublet", g, **kw)
    t_serial = time.perf_counter() - t0

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        rbd.sweep(client, v, "roll_doublet", warm, **kw)
        t0 = time.perf_counter()
        dask = rbd.sweep(client, v, "roll_doublet", g, **kw)
        t_dask = time.perf_counter() - t0
        chunk = rbd.default_chunk_size(n, 2)

    same = all(np.array_equal(a.columns[c], b.columns[c]) for a, b in zip(serial, dask) for c in a.columns)
    print(f"{n} runs (3 s roll doublet, dt 1e-4 s, RK4, logged at 10 Hz), {sum(r.summary['steps'] for r in serial)} steps")
    print(f"serial           {t_serial:7.3f} s  ({1e3 * t_serial / n:.2f} ms per run)")
    print(f"dask, 2 workers  {t_dask:7.3f} s  ({n // chunk + (n % chunk > 0)} tasks of {chunk} runs)")
    print(f"ratio dask/serial {t_dask / t_serial:.3f} (target < 0.6); results identical: {same}")


if __name__ == "__main__":
    main()
