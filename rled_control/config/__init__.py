"""What a config is made of, below both the controllers' sections and the scenario.

* :mod:`~rled_control.config.values` — the value types of a config (numbers, per-joint
  vectors, parameter vectors, paths) and :class:`~rled_control.config.values.ConfigSection`,
  the base of every section;
* :mod:`~rled_control.config.registry` — the controllers a scenario can name: each one's
  :class:`~rled_control.config.registry.ControllerType` (section, resolution, construction,
  declared capabilities) and :func:`~rled_control.config.registry.register_controller`.

Nothing here imports :mod:`rled_control.controllers` or :mod:`rled_control.scenario`; the
registry imports the built-in list by name on its first look-up.
"""
