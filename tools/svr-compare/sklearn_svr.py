#!/usr/bin/env python3
"""scikit-learn's SVR (libsvm) on the data of tools/bench/benches/svr.rs, for the
side-by-side figures in BENCHMARKS.md ("The SVR solver").

    python3 -m venv /tmp/skl && /tmp/skl/bin/pip install scikit-learn
    /tmp/skl/bin/python tools/svr-compare/sklearn_svr.py
    (cd tools/bench && cargo bench --bench svr)

Same settings as primo's solver: Gaussian kernel exp(-|u - v|^2 / eps) (gamma = 1 / eps),
C, the loss width, stopping tolerance 1e-3, shrinking off. The kernel matrix is computed
inside each fit in both (primo: once per fit here, as the bench does). Prints the median of
repeated fits and the predictions' agreement with the bench's data is left to the tests
(primo's solver is checked against linfa-svm's in tools/bench/tests/svr_linfa.rs).
"""
import math
import statistics
import time

import numpy as np
from sklearn.svm import SVR


def data(n):
    x, y = [], []
    for s in range(n):
        phi = 2 * math.pi * s / n
        for r in (0.8, 1.0, 1.2):
            x.append([r * math.cos(phi), r * math.sin(phi)])
            y.append(math.sin(2 * phi) + 0.3 * math.cos(phi + 0.4))
    return np.array(x), np.array(y)


for n, eps, c, loss in [(64, 0.1, 10.0, 0.005), (64, 0.2, 100.0, 0.005),
                        (180, 0.02, 100.0, 0.005), (180, 0.1, 100.0, 0.02)]:
    x, y = data(n)
    times = []
    for _ in range(10):
        m = SVR(kernel="rbf", gamma=1.0 / eps, C=c, epsilon=loss, tol=1e-3,
                shrinking=False, cache_size=200)
        t = time.perf_counter()
        m.fit(x, y)
        times.append(time.perf_counter() - t)
    print(f"fit {len(x)} points, eps {eps}, C {c}, loss {loss}: "
          f"median {statistics.median(times) * 1e3:.2f} ms "
          f"(min {min(times) * 1e3:.2f}), {m.n_iter_} iterations, "
          f"{len(m.support_)} support vectors")
