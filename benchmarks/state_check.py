"""States checked a second: the compiled one-state check (pmcam.machine.state_check)
against the vectorised kernel (evaluate_constraints), for batches of 1, 64, 1,000 and
100,000 states; on random states (most fail a cheap constraint: early exit) and on the
helix's resolved states (all feasible: every constraint computed), next to the kernel's
rate on a big grid (20,000 poses by 72 centre-limb angles).

Run by hand: ``python benchmarks/state_check.py``.
"""

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import random_poses  # noqa: E402
from pmcam.machine import evaluate_constraints, load_machine  # noqa: E402
from pmcam.machine.state_check import StateChecker  # noqa: E402
from pmcam.resolve import resolve  # noqa: E402
from pmcam.toolpath import read_toolpath  # noqa: E402


def rate(call, n: int, budget: float = 1.0) -> float:
    call()
    runs, start = 0, time.perf_counter()
    while time.perf_counter() - start < budget:
        call()
        runs += 1
    return runs * n / (time.perf_counter() - start)


def main():
    machine = load_machine("seed")
    checker = StateChecker(machine)
    tp = read_toolpath(ROOT / "samples" / "helix_5axis.csv", machine)
    r = resolve(machine, tp, compare=False)
    feasible_poses, feasible_alphas = np.resize(r.poses, (100_000, 6)), np.resize(r.alpha, 100_000)
    random = random_poses(100_000, seed=1)
    random_alphas = np.random.default_rng(2).uniform(-np.pi, np.pi, 100_000)
    print(f"{'states':>8} {'kind':<22} {'compiled /s':>12} {'us/state':>9} {'kernel /s':>12} {'us/state':>9}")
    for n in (1, 64, 1000, 100_000):
        for kind, poses, alphas in (("random (early exit)", random, random_alphas),
                                    ("feasible (every check)", feasible_poses, feasible_alphas)):
            p, a = poses[:n], alphas[:n]
            fast = rate(lambda: checker.valid(p, a), n)
            slow = rate(lambda: evaluate_constraints(machine, p, a[:, None]), n)
            print(f"{n:>8} {kind:<22} {fast:>12,.0f} {1e6 / fast:>9.1f} {slow:>12,.0f} {1e6 / slow:>9.1f}")
    grid = random_poses(20_000, seed=3)
    angles = np.radians(np.arange(-180.0, 180.0, 5.0))
    big = rate(lambda: evaluate_constraints(machine, grid, angles), 20_000 * 72, budget=3.0)
    print(f"kernel on a grid of 20,000 poses x 72 angles: {big:,.0f} states a second")


if __name__ == "__main__":
    main()
