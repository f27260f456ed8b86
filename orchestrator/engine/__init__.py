"""The engine: what runs a co-simulation step by step. One FMU instance and its batched FMI calls
(:mod:`.fmu`, with fmpy's entry points in :mod:`.fmpy_calls`), the Gauss-Seidel order and the
feedthrough test (:mod:`.schedule`), the master that walks the FMI 2.0 calling sequence over every
component (:mod:`.master`), the results recorder (:mod:`.recorder`), the per-component profile
(:mod:`.profiling`), the Ctrl-C guard (:mod:`.interrupt`) and the in-process loop of the same blocks
without FMI (:mod:`.inprocess`). Nothing is imported here, so importing a module stays cheap.
"""
