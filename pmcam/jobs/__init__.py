"""What one command runs, without its command line: ``plan``, ``check`` and ``batch``, and
the inputs they share (the machine loaded for use, the toolpath read).
"""

from pmcam.jobs.inputs import InputOptions
from pmcam.jobs.plan import PlanOptions, run_plan
from pmcam.jobs.check import CheckOptions, run_check
from pmcam.jobs.batch import run_batch
from pmcam.jobs.convert import run_convert

__all__ = ["CheckOptions", "InputOptions", "PlanOptions", "run_batch", "run_check", "run_convert", "run_plan"]
