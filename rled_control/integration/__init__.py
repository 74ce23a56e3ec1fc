"""How a closed loop is integrated, and when it stops.

:mod:`~rled_control.integration.settings` holds :class:`SimulationSettings` (mode, method,
tolerances, rates, noise, camera, backend), and :mod:`~rled_control.integration.early_stop`
the stop rules both loops apply (divergence, stall budgets, interrupts). They sit below
:mod:`rled_control.results` (a record stores the settings) and :mod:`rled_control.compiled`
(the compiled loop applies the same stops), and above the plant and controllers; the loop
itself, which uses all of these, is :mod:`rled_control.simulation`.
"""
