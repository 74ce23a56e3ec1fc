"""The closed loop at compiled speed: one C++ kernel for the plant, SP-ID and both modes.

``kernel/`` (``closed_loop.cpp`` and a header per part) implements the RLED plant
(Pinocchio's ABA and forward kinematics of the true arm), the SP-ID law (the regressor's
generated C functions for h, Ĵ, Y_J, Y_h and dĴ/dt; the composite term and the projections),
the joint stops, the barrier, the voltage limit, the continuous-time right-hand side and the
sampled-data loop with its noise, RK4 and projections. :mod:`~rled_control.compiled.build`
compiles it once per machine and caches it; :mod:`~rled_control.compiled.describe` hands it
a run's plant and controller, packed by the layouts of :mod:`~rled_control.compiled.packing`
(from which the kernel's header of named offsets is generated at build time);
:mod:`~rled_control.compiled.loop` calls it and checks it against the Python code;
:mod:`~rled_control.compiled.drive` runs the simulation's modes through it;
:mod:`~rled_control.compiled.selection` decides, per run, which path computes it and records
why. SciPy's solvers integrate both paths in continuous time and the sampled loop is the
Python one operation by operation, so the two paths give the same trajectories: to round-off
in sampled mode, and in continuous time as close as the adaptive solver lets round-off be (a
one-ulp change of q(0) moves the Python path as far; docs/DESIGN.md section 10).
"""

from rled_control.compiled.build import KernelBuild, load_kernel
from rled_control.compiled.describe import NotCompiledError, describe_loop
from rled_control.compiled.loop import CompiledLoop, CompiledStep
from rled_control.compiled.selection import BackendChoice, choose_backend

__all__ = [
    "BackendChoice",
    "CompiledLoop",
    "CompiledStep",
    "KernelBuild",
    "NotCompiledError",
    "choose_backend",
    "describe_loop",
    "load_kernel",
]
