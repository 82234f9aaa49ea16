"""Fault injection for the sweep tests: an evaluation function that kills, fails or delays.

The product has no crash hook; the tests inject :func:`faulty` into an executor
(``LocalExecutor(2, evaluate=faulty(...))``), or run this file as a script, which replaces
:func:`benchmark.sweep.worker.evaluate_task` before handing its arguments to the real
``slewbench`` command line, so that a real sweep process can be interrupted mid-sweep:

    python tests/sweep_faults.py DELAY_SECONDS sweep SPEC --out DIR ...

Workers are forked from the sweep process, so they run the injected function too.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
import time
from pathlib import Path

if __name__ == "__main__":  # run as a script: import this checkout, not an installed copy
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmark.sweep import worker  # noqa: E402

_EVALUATE = worker.evaluate_task  # the real evaluation, captured before any replacement
EXIT_STATUS = 70


def faulty_evaluate(items, options, *, plan, marks, delay=0.0):
    """Evaluate a task like the sweep's workers, after the faults ``plan`` names.

    Parameters
    ----------
    items, options
        As for :func:`benchmark.sweep.worker.evaluate_task`.
    plan : dict
        Case name -> ``"once"`` (the worker process exits with status 70 on the case's first
        attempt), ``"always"`` (on every attempt) or ``"raise"`` (RuntimeError in the worker).
    marks : str
        Directory of marker files recording first attempts across worker processes.
    delay : float
        Seconds to sleep before each task (so that a sweep can be interrupted reliably).
    """
    if delay:
        time.sleep(delay)
    for _, case in items:
        mode = plan.get(case.name)
        if mode == "raise":
            raise RuntimeError(f"injected fault: raise on {case.name}")
        if mode == "always":
            os._exit(EXIT_STATUS)
        if mode == "once":
            mark = Path(marks) / hashlib.sha256(case.name.encode()).hexdigest()
            if not mark.exists():
                mark.touch()
                os._exit(EXIT_STATUS)
    return _EVALUATE(items, options)


def faulty(plan=None, marks=None, delay=0.0):
    """A picklable ``evaluate(items, options)`` with the faults of :func:`faulty_evaluate`."""
    return functools.partial(faulty_evaluate, plan=dict(plan or {}), marks=str(marks),
                             delay=float(delay))


if __name__ == "__main__":
    worker.evaluate_task = faulty(delay=float(sys.argv[1]))
    from benchmark.cli import main

    sys.exit(main(sys.argv[2:]))
