"""Analyses of the closed loop and of its runs: the sampled-data stability check (:mod:`.stability_check`),
the static interaction-stiffness experiment (:mod:`.stiffness`, its predictions in
:mod:`.stiffness_model`), the lever experiment of Figs. 11-12 (:mod:`.lever`), metrics over results
(:mod:`.metrics`, and per run in ``metrics.json``, :mod:`.run_metrics`), the paper's claims
(:mod:`.claims`), the report over every paper scenario (:mod:`.report`) and the figures
(:mod:`.plotting`). Nothing is imported here, so a run does not load matplotlib or scipy until it plots.
"""
