"""The machine's workspace (the paper's section 3, measured).

:mod:`~pmcam.workspace.pose_grid` samples a box of poses (shares of a box, Figure 3's
dexterity maps); :mod:`~pmcam.workspace.boundary` searches a region of positions for its
boundary on a lattice that grows and refines itself; :mod:`~pmcam.workspace.kinds` holds the
workspace kinds a parallel-robot designer compares (Merlet's maximal, constant-orientation
and total-orientation workspaces) as predicates on positions; :mod:`~pmcam.workspace.mesh`
turns a lattice into a closed boundary mesh and writes it.
"""

from pmcam.workspace.pose_grid import PERIPHERAL, DexterityMap, PoseGrid, WorkspaceResult, analyse, axis_values, dexterity_map

__all__ = ["PERIPHERAL", "DexterityMap", "PoseGrid", "WorkspaceResult", "analyse", "axis_values", "dexterity_map"]
