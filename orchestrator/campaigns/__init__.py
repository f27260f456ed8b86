"""Campaigns: many co-simulations with varied parameters. The campaign file (grid or random sample of one
scenario, :mod:`.campaign`, or named cases each with its own scenario, :mod:`.cases`) and its run on
Dask, one table row per run (:mod:`.sweep`).
Nothing is imported here, so Dask loads only when a sweep runs.
"""
