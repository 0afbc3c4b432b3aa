"""The whole usable workspace of ``seed`` with its boundary, at the default
resolution and refined once more; every kind's volume with its stated error, and whether the
two resolutions agree within their errors.

Run by hand: ``python benchmarks/workspace.py``. Target: the default run (``pmcam workspace``,
which adds the dexterity maps and the pictures) within 60 s on a 2-core machine.
"""

import time

from pmcam.machine.rest import load_machine
from pmcam.workspace.kinds import FLAGS
from pmcam.workspace.survey import SurveySettings, survey


def main():
    machine = load_machine("seed")
    runs = {}
    for levels in (1, 2):
        t = time.perf_counter()
        result = survey(machine, SurveySettings(levels=levels, jobs=0))
        runs[levels] = result.summary()
        print(f"levels {levels}: lattice {runs[levels]['resolution']:g}, {result.evaluated} positions evaluated, "
              f"{time.perf_counter() - t:.1f} s")
    print(f"{'kind':<12} {'variant':<24} {'lattice 0.1':>16} {'lattice 0.05':>16}  agree")
    for name in runs[1]["kinds"]:
        for variant in FLAGS:
            a, b = runs[1]["kinds"][name][variant], runs[2]["kinds"][name][variant]
            agree = abs(a["volume"] - b["volume"]) <= a["error"] + b["error"]
            print(f"{name:<12} {variant:<24} {a['volume']:>8.3f} ± {a['error']:<5.3f} {b['volume']:>8.3f} ± "
                  f"{b['error']:<5.3f}  {'yes' if agree else 'NO'}")
        gain = [runs[k]["kinds"][name]["adaptive_over_fixed"] for k in (1, 2)]
        print(f"{name:<12} adaptive over best fixed alpha: {gain[0] or 0:.2f} and {gain[1] or 0:.2f}")


if __name__ == "__main__":
    main()
