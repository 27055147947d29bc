"""McKelvey's fsid (python/fsid.py of github.com/tomasmckelvey/fsid, GPL) on a dataset that
bench_subspace writes: issue 25's anchor for the frequency-domain subspace method. fsid is run,
never copied: give the folder that holds the fsid.py you downloaded.

Usage: python bench_subspace_fsid.py FSID_DIR DATA.json ORDER ALPHA REPETITIONS
DATA.json: {"omega": [...], "re": [N][p][m], "im": [N][p][m]} (rad/s). ffsid is called in
continuous time (CT=True) with T = 2/ALPHA, the same bilinear map z = (α + s)/(α − s) that
aerorom uses, and q = ORDER + 1 block rows (fsid's own minimum, as in its timing benchmark).
Prints one JSON line: the median wall time (seconds), the order and the normalized error
sqrt(sum ||H - Hr||_F^2 / sum ||H||_F^2) at the data's frequencies (paper 001 eq. 53), computed
here from the returned (A, B, C, D).
"""
import json
import statistics
import sys
import time

import numpy as np


def response(a, b, c, d, omega):
    n = a.shape[0]
    return np.array([c @ np.linalg.solve(1j * w * np.eye(n) - a, b) + d for w in omega])


def main():
    folder, path = sys.argv[1], sys.argv[2]
    order, alpha, repetitions = int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
    sys.path.insert(0, folder)
    import fsid

    with open(path) as f:
        data = json.load(f)
    omega = np.array(data["omega"])
    h = np.array(data["re"]) + 1j * np.array(data["im"])
    times, model = [], None
    for _ in range(repetitions):
        start = time.perf_counter()
        model = fsid.ffsid(omega, h, order, order + 1, dtype="float", estimd=True, CT=True,
                           T=2.0 / alpha)
        times.append(time.perf_counter() - start)
    a, b, c, d = model[:4]
    hr = response(a, b, c, d, omega)
    error = np.sqrt(np.sum(np.abs(h - hr) ** 2) / np.sum(np.abs(h) ** 2))
    stable = bool(np.all(np.linalg.eigvals(a).real < 0))
    print(json.dumps({"seconds": statistics.median(times), "order": int(a.shape[0]),
                      "error": float(error), "stable": stable}))


if __name__ == "__main__":
    main()
