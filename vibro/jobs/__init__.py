"""Running many tasks: on all cores (``pool``), on a Dask cluster (``cluster``), checkpointed and
resumable (``checkpoint``); generic over a task function, so sweeps and basins share them.
"""
