"""Writes the OP4 fixtures of tests/http_op4.rs and tests/op4_read.rs with pyNastran's OP4
writer (an implementation independent of aerorom's reader), and beside each file a JSON file
holding the values written, with Python's exact (shortest round-trip) float repr.

Run from this folder with the test venv's Python (see tests/python-requirements.txt):

    ../../../target/test-venv/bin/python make_op4.py

The generalized aerodynamic matrices are sampled from a Roger-form model
Q(s) = A0 + A1 s + A2 s^2 + sum_l R_l s / (s + beta_l), laid out as an aeroelastic solution
writes QHH: n_h rows and n_h * N columns, block j = Q(i k_j) for the j-th (Mach, k) pair in
MKAERO order (Mach-major).
"""

import json
import sys

import numpy as np
import scipy.sparse as sp
from pyNastran.op4.op4 import OP4, _write_sparse_matrix_ascii

RNG = np.random.default_rng(20261214)
N_H = 3
BETAS = [0.2, 0.6]


def roger_coefficients(structural_zeros):
    """A0, A1, A2 and the lag residues; entries in structural_zeros are zero in all of them
    (so that the sparse files hold several strings per column)."""
    coefficients = [RNG.normal(size=(N_H, N_H)) for _ in range(3 + len(BETAS))]
    for c in coefficients:
        for (i, j) in structural_zeros:
            c[i, j] = 0.0
    return coefficients


def q_of(coefficients, s, mach):
    """Q(s) at one Mach number (Prandtl-Glauert scaling of the whole matrix)."""
    a0, a1, a2, *residues = coefficients
    q = a0 + a1 * s + a2 * s * s
    for r, beta in zip(residues, BETAS):
        q = q + r * s / (s + beta)
    return q / np.sqrt(1.0 - mach * mach)


def qhh(coefficients, ks, machs):
    blocks = [q_of(coefficients, 1j * k, m) for m in machs for k in ks]
    return np.hstack(blocks)


def values_json(name, matrix, precision, **extra):
    m = np.asarray(matrix.todense() if sp.issparse(matrix) else matrix)
    entry = {
        "name": name,
        "precision": precision,
        "complex": bool(np.iscomplexobj(m)),
        "nrows": int(m.shape[0]),
        "ncols": int(m.shape[1]),
        "re": [[float(x) for x in row] for row in m.real],
        "im": [[float(x) for x in row] for row in (m.imag if np.iscomplexobj(m) else 0 * m.real)],
    }
    entry.update(extra)
    return entry


def save(stem, matrices, entries, **meta):
    """matrices: name -> (form, matrix) for pyNastran; entries: the JSON of every matrix."""
    precision = meta.pop("precision", "default")
    OP4().write_op4(f"{stem}.op4", matrices, name_order=list(matrices),
                    precision=precision, is_binary=meta.pop("binary", False))
    with open(f"{stem}.json", "w") as f:
        json.dump({"file": f"{stem}.op4", **meta, "matrices": entries}, f, indent=1)
        f.write("\n")


def main():
    ks = [0.001, 0.01, 0.05, 0.1, 0.3, 0.6, 1.0, 1.5]
    coefficients = roger_coefficients([])
    q = qhh(coefficients, ks, [0.0])

    # dense, complex, double precision (type 4)
    save("qhh_dense_double", {"QHH": (2, q)},
         [values_json("QHH", q, "double")], k=ks, mach=None)

    # dense, complex, single precision (type 3): the JSON holds the doubles before rounding
    save("qhh_dense_single", {"QHH": (2, q.astype(np.complex64))},
         [values_json("QHH", q, "single")], k=ks, mach=None, precision="single")

    # sparse (strings with the one-word row header), complex double: a coupling pattern with
    # zeros inside columns, so a column has several strings
    sparse_coefficients = roger_coefficients([(1, 0), (0, 2), (2, 0)])
    qs = qhh(sparse_coefficients, ks, [0.0])
    save("qhh_sparse_double", {"QHH": (2, sp.coo_matrix(qs))},
         [values_json("QHH", qs, "double")], k=ks, mach=None)

    # bigmat sparse (two-word string headers, negative row count in the header), written by
    # pyNastran's own sparse writer with is_big_mat=True
    with open("qhh_bigmat_double.op4", "w") as f:
        _write_sparse_matrix_ascii(f, "QHH", sp.coo_matrix(qs), form=2, is_big_mat=True)
    with open("qhh_bigmat_double.json", "w") as f:
        json.dump({"file": "qhh_bigmat_double.op4", "k": ks, "mach": None,
                   "matrices": [values_json("QHH", qs, "double")]}, f, indent=1)
        f.write("\n")

    # several Mach numbers, Mach-major blocks
    machs = [0.3, 0.6, 0.8]
    ks_m = [0.01, 0.1, 0.3, 0.6, 1.0]
    qm = qhh(coefficients, ks_m, machs)
    save("qhh_multi_mach", {"QHH": (2, qm)},
         [values_json("QHH", qm, "double")], k=ks_m, mach=machs)

    # several matrices in one file: real dense double and single, real sparse single, and
    # QHH in the middle
    khh = RNG.normal(size=(2, 4))
    khh[0, 1] = 0.0  # a column that starts below row 1
    khh[:, 2] = 0.0  # a null column (not written)
    mhh = RNG.normal(size=(2, 2)).astype(np.float32)
    bhh = np.array([[1.5, 0.0, -2.25], [0.0, 0.0, 4.0], [3.0, 0.0, 0.125]])
    save("several", {
        "KHH": (2, khh),
        "QHH": (2, q),
        "MHH": (1, mhh),
        "BHH": (2, sp.coo_matrix(bhh.astype(np.float32))),
    }, [
        values_json("KHH", khh, "double"),
        values_json("QHH", q, "double"),
        values_json("MHH", mhh.astype(np.float64), "single"),
        values_json("BHH", bhh, "single"),
    ], k=ks, mach=None)

    # binary OP4 (not accepted: the reader reads the formatted files only)
    save("qhh_binary", {"QHH": (2, q)}, [values_json("QHH", q, "double")],
         k=ks, mach=None, binary=True)


if __name__ == "__main__":
    sys.exit(main())
