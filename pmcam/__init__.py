"""pmcam: trajectory planning for a 7-actuator redundant parallel machining manipulator.

Layers, lowest first (a module imports only from layers below it; tests/test_layers.py
walks the imports):

1. :mod:`pmcam.errors`, :mod:`pmcam.files.arrays` (long arrays on disk), :mod:`pmcam.files.atomic`
   (atomic files), :mod:`pmcam.machine.frames` (rotations and frames).
2. :mod:`pmcam.machine.model` (machine files, parsed purely), :mod:`pmcam.machine.kinematics`,
   :mod:`pmcam.machine.dexterity` (Table 1 indices), :mod:`pmcam.machine.constraints` (workspace
   constraints with margins), :mod:`pmcam.machine.rest` (the rest configuration; machines
   loaded for use).
3. :mod:`pmcam.toolpath` (readers), :mod:`pmcam.jobs.inputs` (a job's machine and toolpath).
4. :mod:`pmcam.resolve` (centre-limb and torsion choice along a path),
   :mod:`pmcam.timing` (time parameterisation), :mod:`pmcam.log` (MCAP logs).
5. :mod:`pmcam.report.rows` (report dictionaries), :mod:`pmcam.report.plots`, :mod:`pmcam.workspace`
   (the paper's workspace analysis).
6. :mod:`pmcam.jobs.check`, :mod:`pmcam.jobs.plan`, :mod:`pmcam.jobs.batch`: the jobs the commands run.
"""

__version__ = "0.1.0"
