"""A stream as LinuxCNC plays it: a ``halstreamer`` file and the HAL that wires
``streamer`` through ``limit3`` to the joints' position commands.

Files (the stream's unit, the machine's): ``NAME.stream`` has seven float columns, one line
a servo period, each value as ``%.17g`` (``halstreamer`` reads it with ``strtod``, so the
controller gets the plan's doubles exactly); ``NAME-load.stream`` is a one-bit channel that
holds ``limit3``'s ``load`` for the first two periods, so that it starts on the stream's
first sample instead of ramping from 0; ``NAME.hal`` loads the components on
``servo-thread``; ``NAME-sim.hal`` plays the stream in ``halrun`` (threads, sampler, ``ddt``),
for a test without a machine.
"""

from __future__ import annotations

import numpy as np

from pmcam.export.stream import ServoStream
from pmcam.files.atomic import atomic_output

#: streamer FIFO depth the HAL asks for at most (samples): a longer stream is fed by
#: ``halstreamer`` while it plays (it blocks while the FIFO is full).
MOST_DEPTH = 1 << 20
#: What the simulation samples per joint: the difference between limit3's output and the
#: stream, times this (so that one ulp of a position shows in halsampler's six decimals),
#: the output's velocity and its acceleration (``ddt``).
DIFFERENCE_GAIN = 1e15


def write_stream(path, stream: ServoStream) -> None:
    """The halstreamer file: one line per sample, seven columns."""
    with atomic_output(path) as handle:
        np.savetxt(handle, stream.position, fmt="%.17g", delimiter=" ")


def write_load_stream(path) -> None:
    """The load channel: 1 for two periods, then 0 (streamer holds the last value)."""
    with atomic_output(path) as handle:
        handle.write("1\n1\n0\n")


def depth(stream: ServoStream) -> int:
    return min(len(stream.position) + 1, MOST_DEPTH)


def hal_text(stream: ServoStream, vmax: np.ndarray, amax: np.ndarray, name: str, source: str) -> str:
    """The HAL file: streamer channel 0 (positions), channel 1 (limit3's load), one limit3
    per joint with the machine's limits, its output on signal ``pmcam-<joint>-pos-cmd``;
    both channels start on signal ``pmcam-go``."""
    n = len(stream.names)
    lines = [f"# pmcam export of {source}: {n} joints, {len(stream.position)} samples, "
             f"period {stream.period_ns} ns, positions in {stream.unit}",
             "# Needs a thread 'servo-thread' at that period. Net each pmcam-<joint>-pos-cmd to the",
             "# joint's drive (its position command); set pmcam-go to 1 once both FIFOs are fed:",
             f"#   halstreamer -c 1 {name}-load.stream ; halstreamer -c 0 {name}.stream & ; halcmd sets pmcam-go 1",
             f"loadrt streamer depth={depth(stream)},4 cfg={'f' * n},b",
             "loadrt limit3 names=" + ",".join(f"pmcam-limit-{j}" for j in stream.names),
             "addf streamer.0 servo-thread", "addf streamer.1 servo-thread",
             *(f"addf pmcam-limit-{j} servo-thread" for j in stream.names),
             "net pmcam-go => streamer.0.enable streamer.1.enable",
             "sets pmcam-go 0",
             "net pmcam-load streamer.1.pin.0 => " + " ".join(f"pmcam-limit-{j}.load" for j in stream.names)]
    for k, j in enumerate(stream.names):
        lines += [f"setp pmcam-limit-{j}.maxv {float(vmax[k])!r}",
                  f"setp pmcam-limit-{j}.maxa {float(amax[k])!r}",
                  f"net pmcam-{j}-stream streamer.0.pin.{k} => pmcam-limit-{j}.in",
                  f"net pmcam-{j}-pos-cmd <= pmcam-limit-{j}.out"]
    return "\n".join(lines) + "\n"


def sim_hal_text(stream: ServoStream, name: str) -> str:
    """halrun's script: the thread, the HAL file, and per joint the scaled difference
    between limit3's output and the stream and the output's ddt and ddt of that, all
    sampled from the period the stream starts; ends when every sample is taken.
    ``halrun -f NAME-sim.hal`` writes ``NAME-sampled.txt`` in the directory it runs in."""
    n, count = len(stream.names), len(stream.position)
    lines = [f"# pmcam: play {name}.stream through streamer -> limit3 -> sampler in halrun",
             f"loadrt threads name1=servo-thread period1={stream.period_ns} fp1=1",
             f"source {name}.hal",
             f"loadrt sum2 names=" + ",".join(f"pmcam-diff-{j}" for j in stream.names),
             f"loadrt scale names=" + ",".join(f"pmcam-gain-{j}" for j in stream.names),
             f"loadrt ddt names=" + ",".join(f"pmcam-vel-{j},pmcam-acc-{j}" for j in stream.names),
             f"loadrt sampler depth={min(count + 1, MOST_DEPTH)} cfg={'f' * 3 * n}"]
    for k, j in enumerate(stream.names):
        lines += [f"addf pmcam-diff-{j} servo-thread", f"addf pmcam-gain-{j} servo-thread",
                  f"addf pmcam-vel-{j} servo-thread", f"addf pmcam-acc-{j} servo-thread",
                  f"setp pmcam-diff-{j}.gain1 -1", f"setp pmcam-gain-{j}.gain {DIFFERENCE_GAIN!r}",
                  f"net pmcam-{j}-pos-cmd => pmcam-diff-{j}.in0 pmcam-vel-{j}.in",
                  f"net pmcam-{j}-stream => pmcam-diff-{j}.in1",
                  f"net pmcam-{j}-diff pmcam-diff-{j}.out => pmcam-gain-{j}.in",
                  f"net pmcam-{j}-diff-scaled pmcam-gain-{j}.out => sampler.0.pin.{k}",
                  f"net pmcam-{j}-vel pmcam-vel-{j}.out => pmcam-acc-{j}.in sampler.0.pin.{n + k}",
                  f"net pmcam-{j}-acc pmcam-acc-{j}.out => sampler.0.pin.{2 * n + k}"]
    lines += ["addf sampler.0 servo-thread", "net pmcam-go => sampler.0.enable",
              "start", f"loadusr -w halstreamer -c 1 {name}-load.stream"]
    if count + 1 <= MOST_DEPTH:
        lines.append(f"loadusr -w halstreamer -c 0 {name}.stream")
    else:
        lines += [f"loadusr halstreamer -c 0 {name}.stream", "loadusr -w sleep 2"]
    lines += ["sets pmcam-go 1", f"loadusr -w halsampler -c 0 -n {count} {name}-sampled.txt"]
    return "\n".join(lines) + "\n"


def write_linuxcnc(directory, stream: ServoStream, vmax, amax, name: str, source: str) -> list:
    """Write the four files; returns their paths."""
    from pathlib import Path
    d = Path(directory)
    paths = [d / f"{name}.stream", d / f"{name}-load.stream", d / f"{name}.hal", d / f"{name}-sim.hal"]
    write_stream(paths[0], stream)
    write_load_stream(paths[1])
    for path, text in ((paths[2], hal_text(stream, vmax, amax, name, source)), (paths[3], sim_hal_text(stream, name))):
        with atomic_output(path) as handle:
            handle.write(text)
    return paths
