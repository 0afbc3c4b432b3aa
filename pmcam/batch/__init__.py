"""Where batched work runs: in this process, on a pool of processes or on a Dask cluster
(the ``--jobs`` and ``--scheduler`` of the commands).
"""

from pmcam.batch.executors import Mapper, mapper

__all__ = ["Mapper", "mapper"]
