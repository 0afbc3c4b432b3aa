"""pmcam: trajectory planning for a 7-actuator redundant parallel machining manipulator.

Modules, one concept each: :mod:`pmcam.frames` (rotations, frames), :mod:`pmcam.machine`
(machine files), :mod:`pmcam.kinematics` (inverse and forward kinematics, Jacobians),
:mod:`pmcam.dexterity` (Table 1 indices), :mod:`pmcam.constraints` (workspace
constraints with margins), :mod:`pmcam.toolpath` (CSV and APT readers),
:mod:`pmcam.redundancy` (centre-limb and torsion choice along a path),
:mod:`pmcam.timing` (time parameterisation), :mod:`pmcam.log` (MCAP logs),
:mod:`pmcam.plan` (the whole plan of one toolpath), :mod:`pmcam.batch` (many toolpaths),
:mod:`pmcam.workspace` (the paper's workspace analysis), :mod:`pmcam.report` and
:mod:`pmcam.plots` (reports and pictures).
"""

__version__ = "0.1.0"
