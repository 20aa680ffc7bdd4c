"""`certgrasp batch`: certify a part catalogue, one plan file and one results row per object.

catalogue.py reads INPUT, job.py plans one object (as `certgrasp plan` does), local.py and
ray_runner.py run the jobs (a local process pool, or Ray tasks), results.py keeps
results.csv and the plans whole across kills, run.py ties them together.
"""

from certgrasp_ros.batch.run import BatchOptions, BatchSummary, run_batch

__all__ = ["BatchOptions", "BatchSummary", "run_batch"]
