"""pmcam: trajectory planning for a 7-actuator redundant parallel machining manipulator.

Layers, lowest first (a module imports only from layers below it; tests/test_layers.py
walks the imports):

1. :mod:`pmcam.errors`, :mod:`pmcam.store` (long arrays on disk), :mod:`pmcam.io`
   (atomic files), :mod:`pmcam.frames` (rotations and frames).
2. :mod:`pmcam.machine` (machine files, parsed purely), :mod:`pmcam.kinematics`,
   :mod:`pmcam.dexterity` (Table 1 indices), :mod:`pmcam.constraints` (workspace
   constraints with margins), :mod:`pmcam.rest` (the rest configuration; machines
   loaded for use).
3. :mod:`pmcam.toolpath` (readers), :mod:`pmcam.inputs` (a job's machine and toolpath).
4. :mod:`pmcam.resolve` (centre-limb and torsion choice along a path),
   :mod:`pmcam.timing` (time parameterisation), :mod:`pmcam.log` (MCAP logs).
5. :mod:`pmcam.report` (report dictionaries), :mod:`pmcam.plots`, :mod:`pmcam.workspace`
   (the paper's workspace analysis).
6. :mod:`pmcam.check`, :mod:`pmcam.plan`, :mod:`pmcam.batch`: the jobs the commands run.
"""

__version__ = "0.1.0"
