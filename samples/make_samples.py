"""Regenerate the bundled sample toolpaths: ``python samples/make_samples.py``.

Every sample is sized for the seed machine (unit mm, workspace about x, y in +-0.3,
z about 1.9 to 2.2) and, as the kinematics spec advises, runs the platform tilted and
twisted: tilt about 25 to 45 deg, torsion kept on one side of zero.
"""

from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def write(name, header, rows, comment):
    with open(HERE / name, "w") as f:
        f.write(f"# {comment}\n")
        f.write(",".join(header) + "\n")
        for row in rows:
            f.write(",".join(v if isinstance(v, str) else f"{v:.6f}" for v in row) + "\n")


def axis(tilt_deg, azimuth_deg):
    t, a = np.radians(tilt_deg), np.radians(azimuth_deg)
    return np.array([np.cos(a) * np.sin(t), np.sin(a) * np.sin(t), np.cos(t)])


def helix():
    """Five-axis: the tool axis (tilt 45) winds 400 deg of azimuth around a descending helix."""
    u = np.linspace(0.0, 1.0, 641)
    az = 400.0 * u
    rows = []
    for t, a in zip(u, az):
        p = [0.1 * np.cos(np.radians(a)), 0.1 * np.sin(np.radians(a)), 2.05 - 0.04 * t]
        rows.append([*p, *axis(45.0, a), 30.0])
    write("helix_5axis.csv", ["x", "y", "z", "i", "j", "k", "feed"], rows,
          "five-axis helix: tool axis tilted 45 deg winding 400 deg of azimuth (alpha must wrap)")


def raster():
    """Five-axis raster over a saddle z = 2 + 0.4 (x^2 - y^2); the tool axis is the surface
    normal leaned 35 deg towards -y (a fixed lead angle), zig-zag passes joined by cuts."""
    rows = []
    xs = np.linspace(-0.15, 0.15, 61)
    for k, y in enumerate(np.linspace(-0.12, 0.12, 7)):
        for x in (xs if k % 2 == 0 else xs[::-1]):
            z = 2.0 + 0.4 * (x * x - y * y)
            normal = np.array([-0.8 * x, 0.8 * y, 1.0])
            normal /= np.linalg.norm(normal)
            lean = normal + np.tan(np.radians(35.0)) * np.array([0.0, -1.0, 0.0])
            rows.append([x, y, z, *(lean / np.linalg.norm(lean))])
    write("raster_5axis.csv", ["x", "y", "z", "i", "j", "k"], rows,
          "five-axis raster over a saddle, tool axis = normal leaned 35 deg (zig-zag)")


def flank():
    """Six-axis: a circle at tilt 40 and torsion -50 held fixed; the tilt azimuth turns with
    the circle (phi from 0 to 360) so psi = torsion - phi."""
    rows = []
    for a in np.linspace(0.0, 360.0, 361):
        r = np.radians(a)
        rows.append([0.1 * np.cos(r), 0.1 * np.sin(r), 2.0, a, 40.0, -50.0 - a, 20.0])
    write("circle_6axis.csv", ["x", "y", "z", "phi", "theta", "psi", "feed"], rows,
          "six-axis circle: tilt 40, torsion -50 held, tilt azimuth turning with the circle")


def arcs(tilt_deg, lean_deg):
    """Three arcs (tool tilt ``tilt_deg``, axis azimuth ``lean_deg`` from the arc's
    direction), each starting with a rapid row."""
    rows = []
    for radius, start in [(0.08, 0.0), (0.12, 120.0), (0.1, 240.0)]:
        for j, a in enumerate(np.linspace(start, start + 120.0, 41)):
            r = np.radians(a)
            rows.append([radius * np.cos(r), radius * np.sin(r), 2.0, *axis(tilt_deg, a + lean_deg),
                         "rapid" if j == 0 else "cut", 25.0])
    return rows


def rapids():
    """Five-axis: three arcs joined by rapid moves (tool tilt 45, the axis leaning against
    the arc's tangent), and the same arcs at tilt 35 leaning along it, whose first arc
    admits only positive tool torsion while the rest pose has negative: no positioning
    move can join them (a refusal case)."""
    header = ["x", "y", "z", "i", "j", "k", "motion", "feed"]
    write("rapids_5axis.csv", header, arcs(45.0, -90.0), "five-axis arcs joined by rapid moves")
    write("untwisted_rapid_5axis.csv", header, arcs(35.0, 90.0),
          "five-axis arcs whose first one no positioning move from rest reaches (torsion sides)")


def crossing():
    """The tool axis swings past the zenith over the centre (tilt 40 -> 12 -> 40, azimuth
    162 -> -18). Six-axis form: untwisted (torsion 0) all along, so it runs through the
    untwisted singularity band around the level pose and is refused. Five-axis form: the
    planner chooses the torsion and keeps the platform out of that band."""
    u = np.linspace(-1.0, 1.0, 201)
    rows5, rows6 = [], []
    for t in u:
        tilt = 12.0 + 28.0 * t * t
        az = 72.0 - 90.0 * t
        p = [0.15 * t, 0.0, 2.0]
        rows5.append([*p, *axis(tilt, az)])
        rows6.append([*p, az, tilt, -az])
    write("crossing_5axis.csv", ["x", "y", "z", "i", "j", "k"], rows5,
          "five-axis swing past the zenith: planned by choosing the torsion")
    write("crossing_6axis.csv", ["x", "y", "z", "phi", "theta", "psi"], rows6,
          "six-axis swing past the zenith, untwisted: refused (the untwisted singularity band)")


def thin(peak_deg=52.55):
    """Five-axis thin passage: the tool axis winds once around the vertical at tilt 46 over
    a small spiral into the centre, then leans to ``peak_deg`` there and back. At tilt
    52.5 over the centre the feasible band is about 1.5 deg wide in torsion (-19.5 to -18):
    the default 5 deg grid misses it, a 1.25 deg grid holds it."""
    n, k = 8000, 4000
    u = np.linspace(0.0, 1.0, k, endpoint=False)
    v = np.linspace(0.0, 1.0, n - k)
    az = np.concatenate([-360.0 + 360.0 * u, np.zeros(n - k)])
    tilt = np.concatenate([np.full(k, 46.0), 46.0 + (peak_deg - 46.0) * np.sin(np.pi * v) ** 2])
    radius = np.concatenate([0.03 * (1.0 - u), np.zeros(n - k)])
    rows = [[r * np.cos(np.radians(a)), r * np.sin(np.radians(a)), 2.0, *axis(t, a), 30.0]
            for a, t, r in zip(az, tilt, radius)]
    return rows


def thin_passage():
    write("thin_passage_5axis.csv", ["x", "y", "z", "i", "j", "k", "feed"], thin(),
          "five-axis thin passage: tilt 52.55 over the centre, a 1.5 deg band (planned on a 1.25 deg grid)")


#: Ends (x, y, z, phi, theta, psi; deg) of a six-axis swing along which the feasible
#: centre-limb angles split: one branch (alpha near 10 deg) dies at row 46, another
#: (alpha near 170 deg) is born at row 26; no continuous choice runs the whole way.
SWITCH_ENDS = ((-0.175, -0.397, 2.293, 33.6326, 24.4079, -58.3843),
               (-0.111, -0.054, 2.256, -71.2185, 51.1647, 28.9344))


def switch(n=60):
    """Six-axis swing whose centre-limb branch must change once within the cut (a
    reconfiguration), straight in position and in the ZYZ angles."""
    u = np.linspace(0.0, 1.0, n)[:, None]
    a, b = (np.array(e) for e in SWITCH_ENDS)
    return [[*row, 30.0] for row in a + u * (b - a)]


def reconfigure():
    write("reconfigure_6axis.csv", ["x", "y", "z", "phi", "theta", "psi", "feed"], switch(),
          "six-axis swing whose feasible centre-limb angles split: planned with one reconfiguration")


def apt():
    """The helix as APT CLDATA, to show the APT reader."""
    lines = ["$$ pmcam sample: five-axis helix as APT CLDATA", "PARTNO/HELIX", "UNITS/MM",
             "MULTAX/ON", "FEDRAT/30.0,MMPM", "RAPID"]
    for k, a in enumerate(np.linspace(0.0, 360.0, 181)):
        r = np.radians(a)
        p = [0.1 * np.cos(r), 0.1 * np.sin(r), 2.05 - 0.04 * a / 360]
        ax = axis(45.0, a)
        lines.append("GOTO/" + ",".join(f"{v:.6f}" for v in (*p, *ax)))
    lines += ["SPINDL/OFF", "FINI"]
    (HERE / "helix_5axis.apt").write_text("\n".join(lines) + "\n")


def _fmt(v):
    return f"{v:.6f}"


def _changed(names, values, last, signed=False):
    """The words of the values that differ from ``last`` (modal coordinates)."""
    return [f"{n}{'+' if signed and v >= 0 else ''}{_fmt(v)}" for n, v, old in zip(names, values, last) if old != _fmt(v)]


def dialects():
    """The arcs of rapids_5axis.csv (tool tilt 45, rapids between them, feed 25) as APT
    CLDATA and as G-code with tool vectors in the Sinumerik, Heidenhain and Fanuc
    dialects, written the way posts write them (modal words, coordinates only where they
    change), so that the readers can be compared pose for pose."""
    rows = arcs(45.0, -90.0)
    apt = ["$$ pmcam sample: the arcs of rapids_5axis.csv as APT CLDATA", "PARTNO/ARCS", "UNITS/MM", "MULTAX/ON",
           "FEDRAT/25.0"]
    sin = ["; pmcam sample: the arcs of rapids_5axis.csv, Sinumerik with TRAORI (tool vector A3 B3 C3)",
           "N10 G71 G90 G94", "N20 T1 D1 M6", "N30 S12000 M3", "N40 TRAORI", "N50 ORIWKS"]
    hei = ["0 BEGIN PGM ARCS MM", "1 BLK FORM 0.1 Z X-0.2 Y-0.2 Z+1.9", "2 BLK FORM 0.2 X+0.2 Y+0.2 Z+2.1",
           "3 TOOL CALL 1 Z S12000", "4 FUNCTION TCPM F TCP AXIS POS PATHCTRL AXIS",
           "5 ; pmcam sample: the arcs of rapids_5axis.csv, Heidenhain LN with tool vectors"]
    fan = ["%", "O0001 (PMCAM SAMPLE: THE ARCS OF RAPIDS_5AXIS.CSV, FANUC TCP TYPE 2)", "N10 G21 G90 G94 G17",
           "N20 T1 M6", "N30 S12000 M3", "N40 G43.5 H1 " + " ".join(f"{n}{_fmt(v)}" for n, v in zip("IJK", rows[0][3:6]))]
    last_s, last_f = [None] * 3, [None] * 3
    motion_s = motion_f = feed_s = feed_h = feed_f = None
    for x, y, z, i, j, k, motion, feed in rows:
        rapid = motion == "rapid"
        if rapid:
            apt.append("RAPID")
        apt.append("GOTO/" + ",".join(_fmt(v) for v in (x, y, z, i, j, k)))
        g = "G0" if rapid else "G1"
        words = ([g] if g != motion_s else []) + _changed("XYZ", (x, y, z), last_s)
        words += [f"{n}={_fmt(v)}" for n, v in zip(("A3", "B3", "C3"), (i, j, k)) if _fmt(v) != _fmt(0.0)]
        if not rapid and feed != feed_s:
            words.append(f"F{feed:g}")
            feed_s = feed
        sin.append(f"N{10 * len(sin)} " + " ".join(words))
        motion_s, last_s = g, [_fmt(v) for v in (x, y, z)]
        words = ["LN"] + [f"{n}{'+' if v >= 0 else ''}{_fmt(v)}" for n, v in zip("XYZ", (x, y, z))]
        words += [f"{n}{'+' if v >= 0 else ''}{_fmt(v)}" for n, v in zip(("TX", "TY", "TZ"), (i, j, k))]
        if rapid:
            words.append("FMAX")
        elif feed != feed_h:
            words.append(f"F{feed:g}")
            feed_h = feed
        hei.append(f"{len(hei)} " + " ".join(words))
        words = ([g] if g != motion_f else []) + _changed("XYZ", (x, y, z), last_f)
        words += [f"{n}{_fmt(v)}" for n, v in zip("IJK", (i, j, k))]
        if not rapid and feed != feed_f:
            words.append(f"F{feed:g}")
            feed_f = feed
        fan.append(f"N{10 * (len(fan) - 1)} " + " ".join(words))
        motion_f, last_f = g, [_fmt(v) for v in (x, y, z)]
    apt += ["SPINDL/OFF", "FINI"]
    sin += [f"N{10 * len(sin)} M5", f"N{10 * (len(sin) + 1)} TRAFOOF", f"N{10 * (len(sin) + 2)} M30"]
    hei += [f"{len(hei)} M5", f"{len(hei) + 1} END PGM ARCS MM"]
    fan += [f"N{10 * (len(fan) - 1)} G49", f"N{10 * len(fan)} M30", "%"]
    for name, lines in [("rapids_5axis.apt", apt), ("rapids_5axis_sinumerik.mpf", sin),
                        ("rapids_5axis_heidenhain.h", hei), ("rapids_5axis_fanuc.nc", fan)]:
        (HERE / name).write_text("\n".join(lines) + "\n")


def pocket():
    """Three-axis ISO G-code with arcs (G2/G3 by I J and by R, a full circle, a helical
    ramp): a pocket at z = 2, the tool axis fixed (plan it with --tool-axis)."""
    lines = ["(pmcam sample: a three-axis pocket with arcs; plan with --tool-axis 0.707107,0,0.707107)",
             "G21 G90 G94 G17", "T1 M6", "S12000 M3",
             "G0 X0.06 Y0 Z2.03",
             "G1 Z2.02 F25",
             "G3 X0.06 Y0 Z2.0 I-0.06 J0 (a helical ramp: one turn down to z 2)",
             "G3 X0.06 Y0 I-0.06 J0 (the full circle at z 2)",
             "G1 X0.1",
             "G3 X0 Y0.1 R0.1",
             "G3 X-0.1 Y0 R0.1",
             "G3 X0 Y-0.1 I0.1 J0",
             "G2 X0.1 Y0 R-0.1 (three quarters back, clockwise, R < 0: the long way)",
             "G91 G1 X0.02",
             "G90 G0 Z2.03", "M5", "M30"]
    (HERE / "pocket_3axis.nc").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    helix(); raster(); flank(); rapids(); crossing(); thin_passage(); reconfigure(); apt(); dialects(); pocket()
