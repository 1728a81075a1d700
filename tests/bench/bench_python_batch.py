"""Python overhead of BatchSim.step (a benchmark, not a test): N = 1024 enroute_qc730 quads,
n_steps = 100 per call, one thread. Each call's wall time seen from Python against the C++ time
of the same call (BatchSim.last_step_seconds); the difference is what the binding adds (argument
conversion, the GIL hand-over). Medians and minima over the calls of one run.

    PYTHONPATH=build/python /usr/bin/python3 tests/bench/bench_python_batch.py [--calls 200]
"""

import argparse
import statistics
import time

import rotorbench as rb


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=100)
    a = ap.parse_args()
    v = rb.load_vehicle("enroute_qc730")
    b = rb.BatchSim([v] * a.n, dt=1e-4, threads=1)
    u = b.trim_inputs.copy()
    x0 = b.state.copy()
    b.step(u, a.steps)  # warm-up
    wall, cpp = [], []
    for k in range(a.calls):
        if k % 50 == 0:
            b.state[:] = x0  # back to trim now and then, as the C++ benchmark restarts
        t0 = time.perf_counter()
        b.step(u, a.steps)
        wall.append(time.perf_counter() - t0)
        cpp.append(b.last_step_seconds)
    over = [w - c for w, c in zip(wall, cpp)]
    med_cpp, med_over = statistics.median(cpp), statistics.median(over)
    print(f"BatchSim.step(inputs, n_steps={a.steps}) at N = {a.n}, {b.isa} kernel, {b.threads} thread, {a.calls} calls")
    print(f"  C++ time per call     median {med_cpp * 1e3:8.3f} ms   min {min(cpp) * 1e3:8.3f} ms"
          f"   ({med_cpp / (a.n * a.steps) * 1e9:.1f} ns per vehicle-step)")
    print(f"  Python overhead       median {med_over * 1e6:8.2f} us   min {min(over) * 1e6:8.2f} us")
    print(f"  overhead / C++ time   median {100 * med_over / med_cpp:.3f} %  (target < 10 %)")


if __name__ == "__main__":
    main()
