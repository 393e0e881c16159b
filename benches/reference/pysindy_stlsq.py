"""PySINDy's STLSQ on the paper's configuration, timed as `benches/fresh_fit.rs` times `sins fit`.

Usage: python pysindy_stlsq.py DATA.csv RUNS

Reads the x_* (inputs) and y_* (targets) columns of DATA.csv, keeps the first floor(0.7 m) rows
(the rows `sins fit --train-fraction 0.7` trains on), and times RUNS fits of the degree-2
polynomial library and STLSQ(threshold=0.001, alpha=0, max_iter=10) -- the library's
evaluation included, file reading not. Prints one line: "min MS median MS nonzeros [..]".
Run it with one BLAS thread (OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1) for a fair comparison
with one process of ours on two cores, or without to let NumPy use both.
"""

import csv
import statistics
import sys
import time

import numpy as np
import pysindy as ps

INPUTS = ["x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw"]
TARGETS = ["y_tx", "y_ty", "y_tz", "y_roll", "y_pitch", "y_yaw"]


def read(path):
    with open(path, newline="") as f:
        rows = csv.DictReader(f)
        xs, ys = [], []
        for row in rows:
            if row["x_tx"] == "":
                continue  # a frame without an estimate, as `sins fit` skips it
            xs.append([float(row[c]) for c in INPUTS])
            ys.append([float(row[c]) for c in TARGETS])
    return np.array(xs), np.array(ys)


def main():
    x, y = read(sys.argv[1])
    runs = int(sys.argv[2])
    n = int(np.floor(0.7 * len(x)))
    x, y = x[:n], y[:n]
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        library = ps.PolynomialLibrary(degree=2)
        library.fit(x)
        theta = np.asarray(library.transform(x))
        optimizer = ps.STLSQ(threshold=0.001, alpha=0.0, max_iter=10)
        optimizer.fit(theta, y)
        times.append((time.perf_counter() - start) * 1e3)
    nonzeros = (np.abs(optimizer.coef_) > 0).sum(axis=1).tolist()
    print(f"min {min(times):.1f} median {statistics.median(times):.1f} nonzeros {nonzeros}")


if __name__ == "__main__":
    main()
