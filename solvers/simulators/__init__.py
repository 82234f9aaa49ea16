"""Closed-loop simulators of the laws: the adaptive per-case reference (:mod:`.simulate`) and
the batched fixed-step one (:mod:`.batch`). numpy and scipy only.

Both run the one loop (:mod:`.loop`) and differ only in their integrator, each one module
against the contract of :class:`~solvers.simulators.integrator.Integrator`:
:mod:`.adaptive` (DOP853 per segment) and :mod:`.rk4` (fixed-step RK4 on the batch). The
loop's parts: :mod:`.results` (options and results), :mod:`.measurement` (the star tracker),
:mod:`.guarded` (the law contract's checks), :mod:`.actuated` (the actuator).
"""
