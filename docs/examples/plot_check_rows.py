"""
Which rows a machine cannot reach, and why
==========================================

``pmcam check`` answers per row: is there a torsion and a centre-limb angle, in the rest
configuration's working mode, that satisfy every constraint? Here the bundled toolpath whose
first arc leans into the other working mode, checked by the job ``pmcam check`` runs, and the
binding constraint's margin of each refused row drawn along the path.
"""

from pathlib import Path

import matplotlib.pyplot as plt

from pmcam.jobs import CheckOptions, run_check

# sphinx-gallery runs an example from its own directory, docs/examples
samples = Path.cwd().resolve().parents[1] / "samples"
outcome = run_check(samples / "untwisted_rapid_5axis.csv", CheckOptions())
report = outcome.report
print(f"{report['feasible']} of {report['poses']} rows feasible (working mode {report['machine_mode']:+d})")

refused = [r for r in report["rows"] if not r["feasible"]]
for r in refused[:3]:
    v = r["violations"][0]
    print(f"row {r['row']} (line {r['line']}): {v['constraint']} {v['value']} against {v['limit']}; modes {r['modes']}")

fig, ax = plt.subplots(figsize=(7, 3))
ax.bar([r["row"] for r in refused], [r["violations"][0]["value"] for r in refused])
ax.set_xlabel("row")
ax.set_ylabel("working-mode value (limit 0)")
ax.set_title("rows feasible only in the other working mode")
fig.tight_layout()
