"""Feed reports: where the commanded feed was not held, and which limit bound there.

Rows are 0-based here (the report adds 1); limits are named as in :data:`LIMIT_NAMES`.
"""

from __future__ import annotations

import numpy as np

from pmcam.machine.model import ACTUATOR_NAMES
from pmcam.timing.results import Timed
from pmcam.timing.topp import FEED_LIMIT

LIMIT_NAMES = ([f"{a} velocity" for a in ACTUATOR_NAMES] + [f"{a} acceleration" for a in ACTUATOR_NAMES]
               + ["feed"])


def feed_report(timed: Timed):
    """Share of the executed segment's time at the commanded feed (TCP speed within 1 %),
    and the rows where the feed was reduced, each with the limit that bound it: an
    actuator's velocity or acceleration at the velocity- and acceleration-limited
    optimum, else the jerk limit (the optimum ran at the feed there, the executed
    trajectory does not)."""
    b = timed.binding
    rows = np.floor(timed.grid_rows + 1e-9).astype(int)
    by_row = {}
    for i in range(1, len(b) - 1):
        if b[i] != FEED_LIMIT:
            by_row.setdefault(int(rows[i]), LIMIT_NAMES[b[i]])
    for r in timed.executed_slow_rows:
        by_row.setdefault(int(r), "jerk")
    return timed.executed_at_feed, sorted(by_row.items())


def merge_reductions(reds) -> list[dict]:
    """Runs of consecutive rows where the feed was reduced, each with the limits that
    bound there, most rows first (``limit``: them joined by commas)."""
    runs = []
    for row, limit in sorted(reds):
        if runs and row - runs[-1][-1][0] <= 1:
            runs[-1].append((row, limit))
        else:
            runs.append([(row, limit)])
    out = []
    for run in runs:
        names = [limit for _, limit in run]
        order = sorted(dict.fromkeys(names), key=lambda x: -names.count(x))
        out.append({"first_row": run[0][0], "last_row": run[-1][0], "limit": ", ".join(order)})
    return out
