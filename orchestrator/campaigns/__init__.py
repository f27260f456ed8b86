"""Campaigns: many co-simulations of one scenario with varied parameters. The campaign file (grid or
random sample, :mod:`.campaign`) and its run on Dask, one table row per run (:mod:`.sweep`).
Nothing is imported here, so Dask loads only when a sweep runs.
"""
