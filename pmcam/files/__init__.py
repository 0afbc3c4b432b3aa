"""Files pmcam writes and the arrays it keeps: atomic output (a temporary name renamed
only when complete) and per-row arrays that move to disk when long.
"""

from pmcam.files.atomic import atomic_output, write_csv, write_json

__all__ = ["atomic_output", "write_csv", "write_json"]
