"""MCAP logs of plans, replayable in Foxglove (docs/formats.md, "Logs").

:mod:`~pmcam.log.messages` builds the messages from the plan's arrays at the logged
samples (:mod:`~pmcam.log.scene` the mechanism's primitives), :mod:`~pmcam.log.writer`
gathers those arrays and writes the file, :mod:`~pmcam.log.reader` reads a log back,
:mod:`~pmcam.log.schemas` holds the topics and their schemas (Foxglove's published ones in
``foxglove/``), :mod:`~pmcam.log.layout` a Foxglove layout for the logs, :mod:`~pmcam.log.sample_check` the
logged samples against every constraint. Lengths in the log
are metres (Foxglove's unit), converted from the machine unit.
"""

from pmcam.log.reader import LogContents, flatten, iter_messages, read_log
from pmcam.log.schemas import SCHEMAS, TOPICS
from pmcam.log.sample_check import sample_violations
from pmcam.log.writer import (LogSettings, attach_file, clearance_entry, clearance_text, logged_plan, preview_rows,
                              time_base, write_plan_log)

__all__ = ["write_plan_log", "LogSettings", "read_log", "iter_messages", "flatten", "LogContents", "TOPICS",
           "SCHEMAS", "preview_rows", "attach_file", "logged_plan", "sample_violations", "time_base",
           "clearance_entry", "clearance_text"]
