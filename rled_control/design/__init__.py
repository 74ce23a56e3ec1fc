"""Default rules for any arm: what the one-command path chooses, and why.

Motor sizing and SP-ID gains (:mod:`~rled_control.design.defaults`), the believed descent
flow (:mod:`~rled_control.design.flow`), the seeded draw of wrong initial estimates
(:mod:`~rled_control.design.uncertainty`), and the builder that completes a scenario from an
arm and a target (:mod:`~rled_control.design.from_arm`). Nothing below this package imports it.
"""
