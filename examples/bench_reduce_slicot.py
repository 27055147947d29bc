#!/usr/bin/env python3
"""SLICOT AB09AD for examples/bench_reduce.rs (issue 24 item 2): square-root balanced truncation
(slycot's ab09ad with DICO='C', JOB='B', EQUIL='N', what python-control's balred calls) of the
model the example wrote as a.npy, b.npy, c.npy, timed with the OpenBLAS threads of the
environment (the example runs it with OPENBLAS_NUM_THREADS=1 and without). Then, unless
--no-errors, the relative H2 error of every reduced model in the directory (SLICOT's, new_*,
old_*), all computed the same independent way:

    ||G - Gr||^2 = tr(C P C^T) - 2 tr(C X Cr^T) + tr(Cr Pr Cr^T),
    A P + P A^T + B B^T = 0,  A X + X Ar^T + B Br^T = 0,  Ar Pr + Pr Ar^T + Br Br^T = 0,

by LAPACK's dtrsyl on scipy's real Schur forms of A and Ar.

Usage: python bench_reduce_slicot.py DIR ORDER [--no-errors]  (needs numpy, scipy, slycot)
"""

import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg as sl
from scipy.linalg.lapack import dtrsyl
import slycot


def solve_cross(t, u, s, v, b, br):
    """X with A X + X Ar^T + B Br^T = 0 from A = U T U^T, Ar = V S V^T."""
    rhs = -(u.T @ b) @ (v.T @ br).T
    y, scale, info = dtrsyl(t, s, rhs, trana="N", tranb="T", isgn=1)
    assert info >= 0, info
    return u @ (y / scale) @ v.T


def main():
    d = Path(sys.argv[1])
    order = int(sys.argv[2])
    a, b, c = (np.load(d / f"{x}.npy") for x in "abc")
    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    threads = os.environ.get("OPENBLAS_NUM_THREADS", "default")
    start = time.perf_counter()
    nr, ar, br, cr, hsv = slycot.ab09ad("C", "B", "N", n, m, p, a.copy(), b.copy(), c.copy(), nr=order)
    seconds = time.perf_counter() - start
    print(f"  SLICOT AB09AD, OpenBLAS threads {threads:<8} {seconds:9.2f} s "
          f"(slycot {slycot.__version__}, order {nr})")
    if "--no-errors" in sys.argv:
        return
    models = {"SLICOT": (ar[:nr, :nr], br[:nr], cr[:, :nr])}
    for name in ("old", "new"):
        if (d / f"{name}_a.npy").exists():
            models[name] = tuple(np.load(d / f"{name}_{x}.npy") for x in "abc")
    t, u = sl.schur(a, output="real")
    pg = solve_cross(t, u, t, u, b, b)
    full = np.trace(c @ pg @ c.T)
    errors = []
    for name, (ar, br, cr) in models.items():
        s, v = sl.schur(ar, output="real")
        x = solve_cross(t, u, s, v, b, br)
        pr = solve_cross(s, v, s, v, br, br)
        err2 = full - 2 * np.trace(c @ x @ cr.T) + np.trace(cr @ pr @ cr.T)
        errors.append(f"{name} {np.sqrt(max(err2, 0.0) / full):.6e}")
    print("  relative H2 errors (same formula for all): " + ", ".join(errors))


if __name__ == "__main__":
    main()
