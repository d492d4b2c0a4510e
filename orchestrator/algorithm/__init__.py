"""Algorithm: how time advances and values are exchanged between the slaves (libcosim's ``cosim/algorithm``).

* :mod:`.fixed_step` -- :class:`~.fixed_step.FixedStepAlgorithm`, the fixed-step multi-rate Jacobi algorithm,
  stepped by the C loop;
* :mod:`.reference` -- the same algorithm in plain Python, and the tick times: the specification the C loop is
  tested against, and the loop where it is not built;
* :mod:`.sequential` -- the sequential (Gauss-Seidel) exchange in a declared order;
* :mod:`.native_loop` -- the tick loop in C (``tickloop.c`` and ``lockstep.c``, the extension
  ``orchestrator.algorithm.tickloop``);
* :mod:`.process_split` -- one system stepped by several processes.

Importing this package imports none of its modules: reading a system does not load the stepping engine.
"""
