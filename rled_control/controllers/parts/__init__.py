"""Parts the laws share.

The saturated function s(e) (:mod:`~rled_control.controllers.parts.saturation`), the
projection (14)-(15) (:mod:`~rled_control.controllers.parts.projection`), the joint-limit
barrier (:mod:`~rled_control.controllers.parts.limit_avoidance`), the PI current loop of the
cascaded baselines (:mod:`~rled_control.controllers.parts.current_loop`) and the validation of
gains and vectors (:mod:`~rled_control.controllers.parts.parameters`).
"""
