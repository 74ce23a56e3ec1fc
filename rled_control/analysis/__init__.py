"""Analyses of a scenario, outside the loop.

The paper's sufficient conditions (:mod:`~rled_control.analysis.conditions`), the linearised
test (:mod:`~rled_control.analysis.linearization`), the stability report that combines them
(:mod:`~rled_control.analysis.stability`), and several controllers on one scenario
(:mod:`~rled_control.analysis.comparison`, its figures in
:mod:`~rled_control.analysis.comparison_figures`).
"""
