"""Analyses of the closed loop and of its runs: the sampled-data stability check (:mod:`.stability_check`),
the static interaction-stiffness experiment (:mod:`.stiffness`, its predictions in
:mod:`.stiffness_model`), the lever experiment of Figs. 11-12 (:mod:`.lever`), metrics over results
(:mod:`.metrics`, and per run in ``metrics.json``, :mod:`.run_metrics`), what a run's scenario
says (fault and push times, model mismatch: :mod:`.scenario_facts`), a scenario's ``[expect]``
(:mod:`.expectations`, evaluated by :mod:`.expectations_eval`, written as JUnit by :mod:`.junit`), the paper's
claims a scenario cannot state (:mod:`.claims`), the report over every paper scenario (:mod:`.report`, its model-mismatch section
:mod:`.mismatch_report`) and the figures (:mod:`.plotting`, the lever's :mod:`.lever_plot`). Nothing is imported here, so a run does not load matplotlib or scipy until it plots.
"""
