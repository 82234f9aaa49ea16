"""``slewbench sweep SPEC.toml --out DIR``: run a grid or a random family of cases in parallel.

The spec schema is documented in :mod:`benchmark.sweep.spec` (examples in ``cases/sweeps/``).
The package's modules, one job each:

- :mod:`~benchmark.sweep.worker`: what a worker process does with a task (simulate the laws,
  solve the optimum, return plain data);
- :mod:`~benchmark.sweep.executors`: where tasks run (local processes, a Dask cluster) and the
  retry of tasks whose worker died;
- :mod:`~benchmark.sweep.parts`: the resumable store of one part file per case, and the rows;
- :mod:`~benchmark.sweep.aggregates`: the statistics per law and parameter bin;
- :mod:`~benchmark.sweep.orchestrate`: the sweep itself (lock, signals, rebuilt outputs);
- :mod:`~benchmark.sweep.command`: the command line.

Output files (all written atomically: temporary file + ``os.replace``)
----------------------------------------------------------------------
``DIR/parts/<case sha256[:16]>-<options hash[:12]>.json``
    One per completed case (see :mod:`benchmark.sweep.parts`): the unit of resumption.
``DIR/results.csv``
    One row per case and law (columns in :data:`BASE_COLUMNS`, the spec's parameter columns
    after ``case_sha256``), cases in spec order.
``DIR/summary.json``
    Provenance, the spec, the run options and their hash, counts, failures and the aggregate
    tables as data; ``"complete": true`` once every case has a part.
``DIR/aggregate.md``
    Median, 90th percentile and worst (largest) gap per law, in percent, by parameter bin, for
    ``gap`` and ``gap_matched`` (with the optimum off: the same statistics of J_M).

A kill at any moment (SIGINT, SIGTERM, SIGKILL) leaves only complete files; a rerun resumes
and ends with the same rows as an uninterrupted run. SIGINT exits with status 130, SIGTERM
with 143.

Failures are rows, not errors: a diverged law (``status = "diverged"``), an uncertified
optimum (``optimum_status``), an exception inside the worker (``status = "error"``, message
``Type: text``), a case whose worker process died on its retry too
(``status = "worker-died"``). Failed parts are kept (a rerun does not retry them) unless
``--retry-failed``.

Executors: local processes (``--workers N``, default the usable core count), or a Dask
distributed cluster (``--dask tcp://host:port`` or ``--dask local`` for a LocalCluster of
processes). Work is deterministic, so the rows do not depend on the executor (timing columns
aside: ``seconds``).
"""

from .command import add_parser
from .executors import DaskExecutor, LocalExecutor
from .orchestrate import run_sweep
from .parts import BASE_COLUMNS, TIMING_COLUMNS, options_hash, read_results_csv
from .worker import evaluate_task, simulate_laws

__all__ = ["add_parser", "run_sweep", "simulate_laws", "evaluate_task", "options_hash",
           "read_results_csv", "LocalExecutor", "DaskExecutor", "BASE_COLUMNS",
           "TIMING_COLUMNS"]
