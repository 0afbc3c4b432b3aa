"""What a G-code line's words ask for: straight moves and arcs (with G93's feeds), moves of
rotary axes under TCP control and rotary positionings at rest, drilling cycles
(:mod:`pmcam.toolpath.gcode.cycles`) and Fanuc's tilted plane G68.2. Functions of the reader
(:class:`pmcam.toolpath.gcode.reader._Reader`) and the line's words; file units."""

from __future__ import annotations

import math

from pmcam.errors import ToolpathError
from pmcam.toolpath.gcode.cycles import Drill
from pmcam.toolpath.gcode.frames import fanuc_g68_2
from pmcam.toolpath.gcode.words import LineWords


def move(reader, lineno, col, w: LineWords):
    st, m = reader.state, reader.m
    if st.rotary_at_rest and not st.tcp and not m.frame_tilted:
        reader.fail(lineno, col, "X Y Z after a rotary positioning outside TCP control and without a tilted "
                               "working plane are machine positions, not the tool tip on the part: the program "
                               "needs TRAORI, M128 or FUNCTION TCPM, G43.4, or a tilted plane (CYCLE800, PLANE, "
                               "G68.2)")
    target, rapid = w.target, st.motion == "0"
    unknown = [a for a, v in zip("XYZ", target) if math.isnan(v)]
    if unknown:
        if not rapid:
            reader.fail(lineno, col, f"a cutting move before the {', '.join(unknown)} position is known "
                                   "(no earlier move set it)")
        m.position = list(target)
        st.unknown_start.append(lineno)
        return
    if st.motion in ("2", "3"):
        return arc(reader, lineno, col, w)
    inverse_time(reader, lineno, col, w, math.dist(m.position, target))
    m.line_to(lineno, target, rapid)


def inverse_time(reader, lineno, col, w: LineWords, length: float):
    """Under G93, the feed of a G1/G2/G3 move of tip path ``length`` (file units); rapids have none."""
    if reader.state.inverse_time and reader.state.motion != "0":
        if w.inverse_f is None:
            reader.fail(lineno, col, "under G93 (inverse time) every G1, G2 and G3 move needs its F")
        reader.m.inverse_time_feed(length, w.inverse_f)


def arc(reader, lineno, col, w: LineWords):
    st, m = reader.state, reader.m
    if any(math.isnan(v) for v in m.position):
        reader.fail(lineno, col, "an arc before the X, Y and Z positions are known")
    args = (reader.source, lineno, col, w.target, st.plane, st.motion == "2", w.centre, w.radius,
            reader.options.tolerance / reader.file_scale())
    absolute = (st.arc_centres or reader.options.arc_centres) == "absolute"
    try:
        points = m.arc_points(*args, absolute)
    except ToolpathError as exc:
        if w.radius is not None or st.arc_centres or reader.options.arc_centres != "auto" or "circle" not in str(exc):
            raise
        try:
            m.arc_points(*args, True)
        except ToolpathError:
            raise exc from None
        reader.fail(lineno, col, "the arc's end is not on its circle with I, J, K as offsets from its start, and it "
                               "is with I, J, K as the centre's coordinates: give --arc-centres absolute (or "
                               "G90.1 in the file)")
    inverse_time(reader, lineno, col, w, m.arc_length(m.position, points))
    m.follow(lineno, points, w.target)


def rotary_move(reader, lineno, col, w: LineWords):
    st, m = reader.state, reader.m
    angles = dict(m.angles)
    for letter, (v, _) in w.rotary.items():
        base = m.angles[letter]
        if st.incremental and math.isnan(base):
            reader.fail(lineno, w.rotary[letter][1], f"an incremental {letter} before the {letter} angle is known")
        angles[letter] = v + base if st.incremental else v
    unset = [k for k, v in angles.items() if math.isnan(v)]
    if unset:
        reader.fail(lineno, min(c for _, c in w.rotary.values()), f"{', '.join(unset)} unknown: the program turns "
                  f"{', '.join(w.rotary)} before it sets {', '.join(unset)}, and the tool axis needs them all")
    if w.moved and not st.tcp:
        reader.fail(lineno, col, "a move of X Y Z with rotary axes outside TCP control (TRAORI, M128, FUNCTION TCPM, "
                               "G43.4): its X Y Z are machine positions, not the tool tip on the part")
    if not st.tcp or any(math.isnan(v) for v in m.position):
        st.rotary_at_rest = not st.tcp and any(abs(v) > 1e-9 for v in angles.values())
        m.angles, m.axis = angles, m.axis_of(angles)
        if w.moved:
            move(reader, lineno, col, w)
        return
    st.rotary_at_rest = False
    target = w.target if w.moved else list(m.position)
    if st.motion in ("2", "3"):
        reader.fail(lineno, col, "an arc that turns rotary axes is not understood by pmcam")
    inverse_time(reader, lineno, col, w, math.dist(m.position, target))
    m.line_to(lineno, target, st.motion == "0", angles)


def drill(reader, lineno, col, w: LineWords):
    """A drilling cycle's hole at the line's X Y (module :mod:`~pmcam.toolpath.gcode.cycles`)."""
    st, m = reader.state, reader.m
    if st.incremental:
        reader.fail(lineno, col, f"G{st.motion} in incremental mode (G91) is not expanded by pmcam: give G90")
    if st.plane != "17":
        reader.fail(lineno, col, f"G{st.motion} outside the XY plane (G17) is not expanded by pmcam")
    if any(math.isnan(v) for v in m.position):
        reader.fail(lineno, col, f"G{st.motion} before the X, Y and Z positions are known")
    if not st.drill:                      # the initial level: kept until G80 or a motion not a cycle
        st.drill = {"initial": m.position[2]}
    d = st.drill
    if w.radius is not None:
        d["r"] = w.radius
    if 2 in w.given:
        d["z"] = w.target[2]
    if "Q" in w.words:
        d["q"] = abs(reader.value(lineno, w.words["Q"]))
    if "r" not in d or "z" not in d:
        reader.fail(lineno, col, f"G{st.motion} needs its R (the clearance plane) and Z (the bottom)")
    if "L" in w.words and reader.value(lineno, w.words["L"]) != 1:
        reader.fail(lineno, w.words["L"].col, "a drilling cycle's repeats (L) are not expanded by pmcam")
    delta = reader.from_mm(0.254)                  # (LinuxCNC's 0.010 inch)
    retract = d["r"] if st.retract == "99" else max(d["initial"], d["r"])
    cycle = Drill(d["r"], d["z"], retract, d.get("q") if st.motion in ("83", "73") else None,
                  full_retract=st.motion != "73", chip_break=delta, rapid_gap=delta)
    if d["initial"] < d["r"]:             # below the R plane at the start: up to it (at every hole, as rs274)
        m.line_to(lineno, [m.position[0], m.position[1], d["r"]], True)
    x = w.target[0] if 0 in w.given else m.position[0]
    y = w.target[1] if 1 in w.given else m.position[1]
    for point, rapid in cycle.moves(x, y, m.position[2]):
        m.line_to(lineno, list(point), rapid)


def plane_68_2(reader, lineno, w: LineWords):
    """Fanuc G68.2 X Y Z I J K: the tilted plane (origin, ZXZ Euler angles)."""
    angles = [reader.value(lineno, w.ijk[n]) if n in w.ijk else 0.0 for n in "IJK"]
    origin = [w.target[i] if i in w.given else 0.0 for i in range(3)]
    frame = reader.m.frame.copy()
    frame.set_tilt(fanuc_g68_2(*angles), origin)
    reader.m.set_frame(frame)
    reader.m.axis = frame.normal()


def stray_words(reader, lineno, w: LineWords):
    """P, Q, L, E outside what takes them (a dwell's P, a cycle's Q, a setting's P, Q, E): refused."""
    for name, tok in w.words.items():
        if name in ("P", "Q", "E") and w.words.get("dwell"):
            continue
        if name == "E":
            reader.fail(lineno, tok.col, f"E{tok.text} is not understood by pmcam")
        if name in ("L", "P", "Q"):
            what = "a subprogram call" if name == "L" else "a cycle or subprogram parameter"
            reader.fail(lineno, tok.col, f"{name}{tok.text} ({what}) is not understood by pmcam")
