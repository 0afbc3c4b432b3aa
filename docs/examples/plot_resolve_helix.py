"""
Choosing the centre-limb angle along a helix
============================================

Read the bundled five-axis helix, resolve the redundancy (the centre-limb angle alpha and the
torsion about the tool axis) along the whole path, and compare the dexterity of the choice
with the best fixed alpha, as ``pmcam plan`` reports it.
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pmcam.machine import load_machine
from pmcam.resolve import resolve
from pmcam.toolpath import read_toolpath

# sphinx-gallery runs an example from its own directory, docs/examples
samples = Path.cwd().resolve().parents[1] / "samples"
machine = load_machine("seed")
toolpath = read_toolpath(samples / "helix_5axis.csv", machine)
resolution = resolve(machine, toolpath)

s = resolution.s
fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
top.plot(s, np.degrees(np.unwrap(resolution.alpha)), label="alpha")
top.plot(s, np.degrees(resolution.tau), label="torsion")
top.set_ylabel("deg")
top.legend()
bottom.plot(s, resolution.dex, label="chosen")
bottom.axhline(machine.singularity.kappa_v_min,
               color="grey", ls=":", label="threshold")
bottom.set_xlabel(f"path length ({machine.length_unit})")
bottom.set_ylabel("min(kappa_v, kappa_w)")
bottom.legend()
fig.tight_layout()

print(f"{len(toolpath.positions)} poses, least dexterity {resolution.dex.min():.3f}")
for name, entry in resolution.comparison.items():
    print(name, {k: round(v, 3) for k, v in entry.items() if isinstance(v, float)})
