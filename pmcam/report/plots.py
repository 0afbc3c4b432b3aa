"""Pictures of plans. matplotlib is imported only here, and only when a picture is asked for."""

from __future__ import annotations

import numpy as np

from pmcam.files.atomic import atomic_output


def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend (imported only when plotting)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path) -> None:
    """The figure as PNG at ``path``, written atomically, then released."""
    with atomic_output(path, "wb") as handle:
        fig.savefig(handle, format="png")
    _pyplot().close(fig)


def performance_map(resolution, toolpath, path) -> None:
    """Path length s (x) against alpha (y, deg), the best dexterity over torsion as colour,
    infeasible cells masked (grey), and the chosen alpha drawn over it. PNG at ``path``."""
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(10, 4.5), dpi=110)
    ax.set_facecolor("0.75")
    image = None
    for seg in resolution.segments:
        if len(seg.s) < 2:
            continue
        data = np.ma.masked_invalid(seg.best_over_tau.T)
        image = ax.pcolormesh(seg.s, np.degrees(seg.alphas), data, shading="nearest", cmap="viridis",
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
    _save(fig, path)


def dexterity_maps(maps, path) -> None:
    """The paper's Figure 3: max kappa_v and max kappa_w over x, y, one row per height."""
    plt = _pyplot()

    fig, axes = plt.subplots(len(maps), 2, figsize=(10, 4.2 * len(maps)), dpi=100, squeeze=False)
    for row, dmap in zip(axes, maps):
        for ax, name in zip(row, ("kappa_v", "kappa_w")):
            data = getattr(dmap, name)
            image = ax.pcolormesh(dmap.x, dmap.y, data, shading="nearest", cmap="viridis", vmin=0.0)
            ax.set_aspect("equal")
            ax.set_title(f"max {name} over orientation and alpha, z = {dmap.z:g}")
            ax.set_xlabel("x")
            ax.set_ylabel("y")
            fig.colorbar(image, ax=ax)
    fig.tight_layout()
    _save(fig, path)


def workspace_figure(survey, path, heights) -> None:
    """The paper's Figure 4 as a surface: the boundary mesh of the maximal workspace (adaptive
    centre limb) in 3D, and sections at ``heights`` with each kind's adaptive region and the
    maximal one's fixed-alpha and peripheral-only regions outlined. PNG at ``path``."""
    plt = _pyplot()
    from pmcam.workspace.mesh import boundary_mesh
    from pmcam.workspace.survey import sections

    lat = survey.lattice
    fig = plt.figure(figsize=(7 + 4 * len(heights), 7), dpi=100)
    ax = fig.add_subplot(1, 1 + len(heights), 1, projection="3d")
    vertices, faces = boundary_mesh(lat, survey.flag(0, "adaptive"))
    if len(faces):
        ax.plot_trisurf(vertices[:, 0], vertices[:, 1], faces, vertices[:, 2], cmap="viridis", lw=0, alpha=0.9)
    lo, hi = lat.bounds
    half = (hi - lo).max() / 2
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), (lo + hi) / 2):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.set_title(f"{survey.kinds[0].name} workspace, adaptive centre limb\n(boundary mesh, lattice {lat.h:g})")
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    for j, z in enumerate(heights):
        ax2 = fig.add_subplot(1, 1 + len(heights), 2 + j)
        for i, kind in enumerate(survey.kinds):
            zz, x, y, region = sections(survey, i, [z])[0]
            if region.any():
                ax2.contour(x, y, region.astype(float), levels=[0.5], colors=colours[i % len(colours)])
                ax2.plot([], [], color=colours[i % len(colours)], label=kind.name)
        for name, style in (("fixed_alpha", "--"), ("peripheral_only", ":")):
            zz, x, y, region = sections(survey, 0, [z], name)[0]
            if region.any():
                ax2.contour(x, y, region.astype(float), levels=[0.5], colors="k", linestyles=style, linewidths=0.8)
                ax2.plot([], [], color="k", ls=style, lw=0.8, label=f"maximal, {name.replace('_', ' ')}")
        ax2.set_aspect("equal")
        ax2.set_title(f"section z = {zz:g}")
        ax2.set_xlabel("x")
        ax2.set_ylabel("y")
        if j == 0:
            ax2.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    _save(fig, path)


def plan_plot_from_log(log_path, machine, path) -> None:
    """Actuator positions, velocities and accelerations over time with their limits drawn,
    dexterity and alpha along the path, and commanded against actual feed, from a log."""
    plt = _pyplot()

    from pmcam.log import iter_messages
    from pmcam.machine.model import LENGTH_UNITS_M

    to_unit = 1.0 / LENGTH_UNITS_M[machine.length_unit]
    t, pos, vel, acc = [], [], [], []
    for stamp, m in iter_messages(log_path, "/joints"):
        t.append(stamp)
        pos.append([j["position"] * to_unit for j in m["joints"]])
        vel.append([j["velocity"] * to_unit for j in m["joints"]])
        acc.append([j["acceleration"] * to_unit for j in m["joints"]])
    t = (np.array(t) - t[0]) / 1e9
    pos, vel, acc = np.array(pos), np.array(vel), np.array(acc)
    mt, kv, kw, alpha, feed, speed = [], [], [], [], [], []
    for stamp, m in iter_messages(log_path, "/metrics"):
        mt.append(stamp)
        kv.append(m["kappa_v"]); kw.append(m["kappa_w"]); alpha.append(m["alpha_deg"])
        feed.append(m["feed"] if m["cutting"] else np.nan); speed.append(m["tcp_speed"])
    mt = (np.array(mt) - mt[0]) / 1e9 if mt else np.zeros(0)
    act = machine.actuators
    fig, axes = plt.subplots(5, 1, figsize=(11, 14), dpi=90, sharex=True)
    for ax, data, lim, label in ((axes[0], pos, None, "position"), (axes[1], vel, act.velocity_max, "velocity /s"),
                                 (axes[2], acc, act.acceleration_max, "acceleration /s²")):
        for k in range(7):
            ax.plot(t, data[:, k], lw=0.8, label=f"L{k + 1}")
        if lim is not None:
            for v in np.unique(lim):
                ax.axhline(v, color="red", ls="--", lw=0.7)
                ax.axhline(-v, color="red", ls="--", lw=0.7)
        ax.set_ylabel(f"{label} ({machine.length_unit})")
    axes[0].legend(ncol=7, fontsize=7, loc="upper right")
    axes[3].plot(mt, kv, label="kappa_v")
    axes[3].plot(mt, kw, label="kappa_w")
    axes[3].axhline(machine.singularity.kappa_v_min, color="red", ls="--", lw=0.7)
    ax2 = axes[3].twinx()
    ax2.plot(mt, alpha, color="gray", lw=0.8)
    ax2.set_ylabel("alpha (deg)")
    axes[3].set_ylabel("dexterity")
    axes[3].legend(loc="upper left", fontsize=8)
    axes[4].plot(mt, feed, label="commanded feed")
    axes[4].plot(mt, speed, label="TCP speed", lw=0.8)
    axes[4].set_ylabel(f"{machine.length_unit}/min")
    axes[4].set_xlabel("time (s)")
    axes[4].legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def _cylinder_mesh(size, facets=12):
    """(2 * facets, 3) points of a cylinder in its own frame, and its faces, all quads (an
    even ``facets``): the side's, and each cap as a fan of quads from its first point.
    Every face has four points because matplotlib pads polygons of unequal length with
    uninitialised memory, which it then projects (a spurious "overflow encountered in dot",
    now and then, when the caps were 12-gons)."""
    a = np.linspace(0, 2 * np.pi, facets, endpoint=False)
    ring = np.column_stack([np.cos(a) * size["x"] / 2, np.sin(a) * size["y"] / 2, np.zeros(facets)])
    points = np.vstack([ring - [0, 0, size["z"] / 2], ring + [0, 0, size["z"] / 2]])
    quads = [[i, (i + 1) % facets, facets + (i + 1) % facets, facets + i] for i in range(facets)]
    caps = [[base, base + i, base + i + 1, base + i + 2] for base in (0, facets) for i in range(1, facets - 2, 2)]
    return points, quads + caps


def _cube_mesh(size):
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    points = corners * [size["x"], size["y"], size["z"]]
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    return points, faces


def scene_picture(state, path, title: str = "") -> None:
    """One frame of a log's /scene (a :class:`pmcam.log.reader.SceneState`) in an isometric
    view, each entity placed by its frame at that time; lengths in metres. PNG at ``path``."""
    plt = _pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from pmcam.log.reader import pose_matrix

    fig = plt.figure(figsize=(8, 8), dpi=100)
    ax = fig.add_subplot(projection="3d")
    ax.set_proj_type("ortho")
    ax.view_init(elev=35.264, azim=-45)
    every = []

    def place(frame, pose, points):
        m = frame @ pose_matrix(pose)
        out = points @ m[:3, :3].T + m[:3, 3]
        every.append(out)
        return out

    def rgba(c):
        return (c["r"], c["g"], c["b"], c["a"])

    for ident in sorted(state.entities):
        e = state.entities[ident]
        frame = state.frames.get(e["frame_id"], np.eye(4))
        polys, colours = [], []
        for kind, mesh in (("cylinders", _cylinder_mesh), ("cubes", _cube_mesh)):
            for p in e[kind]:
                points, faces = mesh(p["size"])
                points = place(frame, p["pose"], points)
                polys += [points[f] for f in faces]
                colours += [rgba(p["color"])] * len(faces)
        if polys:
            ax.add_collection3d(Poly3DCollection(polys, facecolors=colours, edgecolors="none"))
        for p in e["spheres"]:
            centre = place(frame, p["pose"], np.zeros((1, 3)))
            ax.scatter(*centre.T, s=30, color=[rgba(p["color"])], depthshade=False)
        for line in e["lines"]:
            points = place(frame, line["pose"], np.array([[q["x"], q["y"], q["z"]] for q in line["points"]]).reshape(-1, 3))
            if line["type"] == 1 and len(points):
                points = np.vstack([points, points[:1]])
            if line["colors"]:
                cs = [rgba(c) for c in line["colors"]] + ([rgba(line["colors"][0])] if line["type"] == 1 else [])
                ax.scatter(*points.T, s=4, color=cs, depthshade=False)
            ax.plot(*points.T, color=rgba(line["color"]), lw=max(0.5, line["thickness"] / 2))
    _frame_axes(ax, every)
    ax.set_title(title)
    fig.tight_layout()
    _save(fig, path)

def _frame_axes(ax, every) -> None:
    """Equal axes around every placed point, ticks in mm for a small machine, labelled."""
    unit = "m"
    if every:
        pts = np.vstack(every)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        half = (hi - lo).max() / 2
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), (lo + hi) / 2):
            setter(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        if half < 0.5:                       # a small machine: ticks in mm
            unit = "mm"
            from matplotlib.ticker import FuncFormatter
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
                axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v * 1000:g}"))
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.set_zlabel(f"z ({unit})")
