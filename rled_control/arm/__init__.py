"""The true arm on Pinocchio, no control: URDF reading, the model, inertias, collision, IK.

Modules: :mod:`~rled_control.arm.urdf` (the one parse of a URDF's structure),
:mod:`~rled_control.arm.model` (:class:`ArmModel`), :mod:`~rled_control.arm.reduction` (the
chain base → tip, other joints locked), :mod:`~rled_control.arm.frames` (tip frames),
:mod:`~rled_control.arm.geometry` (meshes), :mod:`~rled_control.arm.robots`
(example-robot-data), :mod:`~rled_control.arm.inertia`, :mod:`~rled_control.arm.collision`,
:mod:`~rled_control.arm.ik`, :mod:`~rled_control.arm.synthetic` (generated chains).
"""
