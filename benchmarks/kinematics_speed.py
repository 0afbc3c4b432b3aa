"""How many (pose, alpha) pairs per second the full set of Table 1 indices is evaluated at.

Run by hand: ``python benchmarks/kinematics_speed.py``. Poses are reachable poses in the
seed machine's working region (tilt and torsion within their limits), 72 alphas each.
Target: at least 2,000,000 pairs/s on a 2-core machine.
"""

import os
import time

import numpy as np

from pmcam.machine.dexterity import dexterity_indices, reference_indices
from pmcam.machine.kinematics import platform_geometry
from pmcam.machine.rest import load_machine


def poses(n, seed=0):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-np.pi, np.pi, 3 * n)
    tau = rng.uniform(-np.pi / 3, np.pi / 3, 3 * n)
    out = np.column_stack([rng.uniform(-0.4, 0.4, 3 * n), rng.uniform(-0.4, 0.4, 3 * n),
                           rng.uniform(1.9, 2.3, 3 * n), phi, rng.uniform(0, np.pi / 3, 3 * n), tau - phi])
    g = load_machine("seed").geometry
    return out[platform_geometry(g, out).real][:n]


def main():
    g = load_machine("seed").geometry
    alphas = np.radians(np.arange(-180.0, 180.0, 5.0))
    p = poses(50_000)
    dexterity_indices(g, p[:100], alphas)            # warm up
    best = 0.0
    for _ in range(3):
        t = time.perf_counter()
        dexterity_indices(g, p, alphas)
        best = max(best, p.shape[0] * len(alphas) / (time.perf_counter() - t))
    q = p[:2000]
    t = time.perf_counter()
    reference_indices(g, q, alphas)
    ref = q.shape[0] * len(alphas) / (time.perf_counter() - t)
    print(f"cores: {os.cpu_count()}")
    print(f"structured path: {best:,.0f} (pose, alpha) pairs/s  ({p.shape[0]} poses x {len(alphas)} alphas, best of 3)")
    print(f"SVD reference  : {ref:,.0f} pairs/s")
    print(f"target 2,000,000 pairs/s: {'met' if best >= 2e6 else 'NOT met'}")


if __name__ == "__main__":
    main()
