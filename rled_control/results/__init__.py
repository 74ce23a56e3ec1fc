"""What a run leaves.

Its record (:mod:`~rled_control.results.record`), the result arrays
(:mod:`~rled_control.results.result`) and their files (:mod:`~rled_control.results.result_file`),
how a run ended early (:mod:`~rled_control.results.divergence`), the record's size check
(:mod:`~rled_control.results.record_size`), the diagnosis of a run that did not reach
(:mod:`~rled_control.results.diagnosis`), the believed trajectory
(:mod:`~rled_control.results.believed`) and the figures (:mod:`~rled_control.results.figures`).
"""
