#!/usr/bin/env python3
"""Balanced truncation of a cantilever beam in physical coordinates: aerorom against SLICOT.

Issue 21, item 1. The beam of tests/engine_physical_beam.rs (60 Euler-Bernoulli elements with
consistent mass, Rayleigh damping with 1% at modes 1 and 5, one force at the tip, deflections at
the tip and at mid-span; x = [q, dq/dt], 240 states, ||A|| ~ 4e13) is reduced to 10, 20 and 40
states by `aerorom reduce` and by SLICOT AB09AD through python-control (`balred`, which calls
AB09AD with EQUIL='N'; AB09AD with EQUIL='S' too), in the same run, on the same matrices. Also
the beam with a rigid-body double integrator and a divergent pole (+0.8) beside it: aerorom,
and python-control's `balred` (AB09MD, ALPHA = 0, for a model with unstable poles).

Every relative H2 error is computed here the same way, from the modal decomposition of (K, M)
(exact H2 inner products of the modes) and the reduced model's poles and residues, over the
reduced model's stable poles (the kept ones are exact and cancel in G - G_r).

Usage: benchmark venv (python3 -m venv /work/venv-bench; pip install control slycot numpy scipy)
    cargo build --bin aerorom
    /work/venv-bench/bin/python examples/bench_beam_slicot.py [path/to/aerorom]
Not run by cargo test.
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import scipy.linalg as sl

LENGTH, BENDING_STIFFNESS, MASS_PER_LENGTH = 1.0, 2.8, 0.314
DAMPING_RATIO, ELEMENTS = 0.01, 60
ORDERS = [10, 20, 40]
MASS, DIVERGENCE = 0.5, 0.8


def beam():
    h = LENGTH / ELEMENTS
    s = BENDING_STIFFNESS / h**3
    ke = s * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                       [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    r = MASS_PER_LENGTH * h / 420
    me = r * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                       [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    n = 2 * ELEMENTS
    k = np.zeros((n + 2, n + 2))
    m = np.zeros((n + 2, n + 2))
    for e in range(ELEMENTS):
        k[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
        m[2 * e:2 * e + 4, 2 * e:2 * e + 4] += me
    k, m = k[2:, 2:], m[2:, 2:]
    omega2, phi = sl.eigh(k, m)
    w1, w5 = np.sqrt(omega2[0]), np.sqrt(omega2[4])
    beta = 2 * DAMPING_RATIO / (w1 + w5)
    alpha = beta * w1 * w5
    deflection = lambda node: 2 * node - 2
    force = np.zeros((n, 1))
    force[deflection(ELEMENTS), 0] = 1
    sensor = np.zeros((2, n))
    sensor[0, deflection(ELEMENTS)] = 1
    sensor[1, deflection(ELEMENTS // 2)] = 1
    damping = alpha * m + beta * k
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(m, k), -np.linalg.solve(m, damping)]])
    b = np.vstack([np.zeros((n, 1)), np.linalg.solve(m, force)])
    c = np.hstack([sensor, np.zeros((2, n))])
    modes = dict(a=alpha + beta * omega2, b=omega2, c=sensor @ phi, f=phi.T @ force)
    return (a, b, c), modes


def with_rigid_body_and_divergence(a, b, c):
    """States [q_beam, q_mass, x_div, dq_beam, dq_mass] as in the test."""
    n = a.shape[0] // 2
    total = 2 * n + 3
    place = np.r_[np.arange(n), np.arange(n, 2 * n) + 2]
    q_mass, x_div, v_mass = n, n + 1, total - 1
    aa = np.zeros((total, total))
    aa[np.ix_(place, place)] = a
    bb = np.zeros((total, 1))
    bb[place] = b
    cc = np.zeros((2, total))
    cc[:, place] = c
    aa[q_mass, v_mass] = 1
    bb[v_mass, 0] = 1 / MASS
    cc[0, q_mass] = 1
    aa[x_div, x_div] = DIVERGENCE
    bb[x_div, 0] = 1
    cc[1, x_div] = 1
    return aa, bb, cc


def modal_h2_squared(modes):
    a, b, c, f = modes["a"], modes["b"], modes["c"], modes["f"]
    s = a[:, None] + a[None, :]
    gap = b[:, None] - b[None, :]
    inner = s / (gap**2 + s * (a[:, None] * b[None, :] + a[None, :] * b[:, None]))
    return float(((c.T @ c) * (f @ f.T) * inner).sum())


def modal_eval(modes, s):
    a, b, c, f = modes["a"], modes["b"], modes["c"], modes["f"]
    return (c * f[:, 0] / (s * s + a * s + b)) @ np.ones(len(a))


def relative_h2_error(modes, ar, br, cr):
    """Over the stable poles of (ar, br, cr): ||G||^2 - 2<G, G_r> + ||G_r||^2 by residues."""
    poles, v = np.linalg.eig(ar)
    left, right = cr @ v, np.linalg.solve(v, br)[:, 0]
    stable = poles.real < -0.01
    poles, left, right = poles[stable], left[:, stable], right[stable]
    reduced = lambda s: (left * right / (s - poles)).sum(axis=1)
    cross = sum(left[:, k] @ modal_eval(modes, -p) * right[k] for k, p in enumerate(poles))
    own = sum(left[:, k] @ reduced(-p) * right[k] for k, p in enumerate(poles))
    full = modal_h2_squared(modes)
    return float(np.sqrt(max((full - 2 * cross + own).real, 0) / full)), int(stable.sum())


def aerorom(binary, model, order):
    a, b, c = model
    body = {"name": "cantilever, physical coordinates", "time": "continuous",
            "frequency_unit": "rad/s", "A": a.tolist(), "B": b.tolist(), "C": c.tolist(),
            "D": [[0.0], [0.0]]}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "beam.json"
        path.write_text(json.dumps(body))
        done = subprocess.run([binary, "reduce", str(path), "--options",
                               json.dumps({"order": order})], capture_output=True, text=True)
    if done.returncode != 0:
        return None, done.stderr.strip()[:200]
    out = json.loads(done.stdout)
    return tuple(np.array(out[key], dtype=float) for key in ("A", "B", "C")), out


def slycot_ab09ad(model, order, equil):
    from slycot import ab09ad
    a, b, c = model
    nr, ar, br, cr, _ = ab09ad("C", "B", equil, a.shape[0], b.shape[1], c.shape[0], a, b, c,
                               nr=order, tol=0.0)
    return ar[:nr, :nr], br[:nr], cr[:, :nr]


def control_balred(model, order):
    import control
    a, b, c = model
    reduced = control.balred(control.ss(a, b, c, np.zeros((c.shape[0], b.shape[1]))), order)
    return reduced.A, reduced.B, reduced.C


def row(label, modes, compute):
    cells = []
    for order in ORDERS:
        try:
            reduced = compute(order)
        except Exception as exc:  # a refusal is a result too
            cells.append(f"{'refused':>12}")
            print(f"  ({label}, {order}: {type(exc).__name__}: {str(exc)[:120]})")
            continue
        if reduced is None:
            cells.append(f"{'refused':>12}")
            continue
        error, stable = relative_h2_error(modes, *reduced)
        cells.append(f"{error:12.3e}" + ("" if stable == order else f" ({stable} stable)"))
    print(f"{label:44s}" + "".join(cells))


def main():
    binary = sys.argv[1] if len(sys.argv) > 1 else "target/debug/aerorom"
    model, modes = beam()
    augmented = with_rigid_body_and_divergence(*model)
    print(f"beam: {model[0].shape[0]} states, ||A||_2 = {np.linalg.norm(model[0], 2):.2e}, "
          f"max |lambda| = {np.abs(np.linalg.eigvals(model[0])).max():.2e}")
    print(f"{'relative H2 error':44s}" + "".join(f"{o:>9d} st" for o in ORDERS))

    def ours(m):
        def run(order):
            reduced, out = aerorom(binary, m, order)
            if reduced is None:
                print(f"  (aerorom, {order}: {out})")
            return reduced
        return run

    row("aerorom reduce", modes, ours(model))
    row("SLICOT AB09AD, EQUIL='N' (control.balred)", modes,
        lambda o: slycot_ab09ad(model, o, "N"))
    row("SLICOT AB09AD, EQUIL='S'", modes, lambda o: slycot_ab09ad(model, o, "S"))
    print("beam + rigid-body double integrator + divergent pole (3 kept, errors of the rest):")
    row("aerorom reduce", modes, ours(augmented))
    row("SLICOT AB09MD, ALPHA=0 (control.balred)", modes,
        lambda o: control_balred(augmented, o + 3))


if __name__ == "__main__":
    main()
