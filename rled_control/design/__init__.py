"""Default rules for any arm: what the one-command path chooses, and why.

The nominal model over a seeded sample (:mod:`~rled_control.design.workspace`), the true
motors and damping (:mod:`~rled_control.design.motors`), the SP-ID gains
(:mod:`~rled_control.design.spid_rules`, with the loops for a given α in
:mod:`~rled_control.design.loop_gains`, the linear design model in
:mod:`~rled_control.design.loop_model`, the saturation and barrier in
:mod:`~rled_control.design.reference_limits` and the composite term's Γ in
:mod:`~rled_control.design.composite`; :mod:`~rled_control.design.defaults` gathers their
names), the believed descent flow (:mod:`~rled_control.design.flow`), the seeded draw of wrong
initial estimates (:mod:`~rled_control.design.uncertainty`), and the builder that completes a
scenario from an arm and a target (:mod:`~rled_control.design.from_arm`). Nothing below this
package imports it.
"""
