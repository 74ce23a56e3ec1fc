"""The true arm on Pinocchio, no control: URDF reading, the model, inertias, collision, IK.

Modules: :mod:`~rled_control.arm.urdf`, :mod:`~rled_control.arm.model` (:class:`ArmModel`),
:mod:`~rled_control.arm.inertia`, :mod:`~rled_control.arm.collision`, :mod:`~rled_control.arm.ik`,
:mod:`~rled_control.arm.synthetic` (generated chains).
"""
