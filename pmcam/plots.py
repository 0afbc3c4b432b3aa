"""Pictures of plans. matplotlib is imported only here, and only when a picture is asked for."""

from __future__ import annotations

import numpy as np

from .report import atomic_output


def performance_map(resolution, toolpath, path) -> None:
    """Path length s (x) against alpha (y, deg), the best dexterity over torsion as colour,
    infeasible cells masked (grey), and the chosen alpha drawn over it. PNG at ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    alphas = np.degrees(resolution.alphas_grid)
    fig, ax = plt.subplots(figsize=(10, 4.5), dpi=110)
    ax.set_facecolor("0.75")
    image = None
    for seg in resolution.segments:
        if len(seg.s) < 2:
            continue
        data = np.ma.masked_invalid(seg.best_over_tau.T)
        image = ax.pcolormesh(seg.s, alphas, data, shading="nearest", cmap="viridis",
                              vmin=0.0, vmax=max(0.3, float(np.nanmax(seg.best_over_tau)) if np.isfinite(seg.best_over_tau).any() else 0.3))
        wrapped = (np.degrees(seg.alpha) + 180.0) % 360.0 - 180.0
        breaks = np.flatnonzero(np.abs(np.diff(wrapped)) > 180.0) + 1
        for part_s, part_a in zip(np.split(seg.s, breaks), np.split(wrapped, breaks)):
            ax.plot(part_s, part_a, color="red", lw=1.5)
    ax.set_xlabel("path length s")
    ax.set_ylabel("centre-limb angle alpha (deg)")
    ax.set_ylim(-180, 180)
    ax.set_title(f"{toolpath.source}: {resolution.settings.objective} (grey: infeasible), chosen alpha in red")
    if image is not None:
        fig.colorbar(image, ax=ax, label=resolution.settings.objective)
    fig.tight_layout()
    with atomic_output(path, "wb") as handle:
        fig.savefig(handle, format="png")
    plt.close(fig)
