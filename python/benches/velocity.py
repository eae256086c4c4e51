"""Speed of the cdsp Python package (a benchmark that prints numbers, not a test).

Targets (issue 13): ``Model.velocity`` on a (100 000, 3) batch >= 5 M states/s on one thread; the overhead
of a one-state call <= 2 µs (its time less the time the batch loop spends per state). Measure a release
wheel (``scripts/setup.sh`` installs one):

    .venv/bin/python python/benches/velocity.py [MODEL.mcap]      # default: out/sample/model.mcap
"""

import os
import sys
import time

import numpy as np

import cdsp


def best(f, repeats, clock=time.thread_time):
    """Fastest of `repeats` runs of f(), seconds: by default of this thread's CPU time (what the targets are
    about on a machine that other jobs share), or of `clock`."""
    times = []
    for _ in range(repeats):
        t0 = clock()
        f()
        times.append(clock() - t0)
    return min(times)


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "out/sample/model.mcap"
    model = cdsp.Model.open(path)
    rng = np.random.default_rng(0)
    g = model.goal
    batch = g + rng.uniform(-0.5, 0.5, size=(100_000, model.dim))
    print(f"model: {path} ({model.family}), cdsp {cdsp.__version__}, load {os.getloadavg()[0]:.2f}")

    model.velocity(batch)
    t = best(lambda: model.velocity(batch), 20)
    w = best(lambda: model.velocity(batch), 20, time.perf_counter)
    per_state = t / len(batch)
    print(f"velocity, (100000, {model.dim}) batch: {t * 1e3:.2f} ms CPU = {len(batch) / t / 1e6:.2f} M states/s"
          f" (target >= 5 M/s); wall {w * 1e3:.2f} ms = {len(batch) / w / 1e6:.2f} M states/s")
    t = best(lambda: model.jacobian(batch), 5)
    print(f"jacobian, (100000, {model.dim}) batch: {t * 1e3:.2f} ms = {len(batch) / t / 1e6:.2f} M states/s")

    x = batch[0].copy()
    calls = 200_000

    def one_state_calls():
        v = model.velocity
        for _ in range(calls):
            v(x)

    t = best(one_state_calls, 5) / calls
    print(f"velocity, one state: {t * 1e6:.3f} µs CPU a call, overhead {(t - per_state) * 1e6:.3f} µs beyond the"
          f" {per_state * 1e9:.0f} ns evaluation (target <= 2 µs)")
    as_list = x.tolist()

    def list_calls():
        v = model.velocity
        for _ in range(calls // 10):
            v(as_list)

    t = best(list_calls, 3) / (calls // 10)
    print(f"velocity, one state given as a list (numpy converts it): {t * 1e6:.3f} µs a call")

    t = best(lambda: model.rollout(x, 0.01, 1000), 10)
    print(f"rollout, 1000 RK4 steps: {t * 1e3:.3f} ms ({4000 / t / 1e6:.2f} M evaluations/s)")


if __name__ == "__main__":
    main()
