"""pyMOR's Loewner reductor on a dataset that bench_realize writes (issue 24 item 4's anchor).

Usage: python bench_loewner_pymor.py DATA.json TOLERANCE REPETITIONS MIMO_HANDLING
(MIMO_HANDLING: "full" for whole matrices, "random" for random tangential directions)
DATA.json: {"omega": [...], "re": [N][p][m], "im": [N][p][m]}. Prints one JSON line: the
median wall time of building the reductor and reducing (seconds), the order and the
normalized error sqrt(sum ||H - Hr||_F^2 / sum ||H||_F^2) at the data's frequencies
(paper 001 eq. 53), the same formula as aerorom's.
"""
import json
import statistics
import sys
import time

import numpy as np
from pymor.reductors.loewner import LoewnerReductor


def main():
    path, tolerance, repetitions = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
    mimo = sys.argv[4]
    with open(path) as f:
        data = json.load(f)
    omega = np.array(data["omega"])
    h = np.array(data["re"]) + 1j * np.array(data["im"])
    s = 1j * omega
    times, rom = [], None
    for _ in range(repetitions):
        start = time.perf_counter()
        # both halves of the data, each point with its conjugate (a real model)
        reductor = LoewnerReductor(s, h, partitioning="even-odd", conjugate=True,
                                   mimo_handling=mimo)
        rom = reductor.reduce(tol=tolerance)
        times.append(time.perf_counter() - start)
    hr = np.array([rom.transfer_function.eval_tf(sk) for sk in s])
    error = np.sqrt(np.sum(np.abs(h - hr) ** 2) / np.sum(np.abs(h) ** 2))
    print(json.dumps({"seconds": statistics.median(times), "order": rom.order,
                      "error": float(error), "pymor": __import__("pymor").__version__}))


if __name__ == "__main__":
    main()
