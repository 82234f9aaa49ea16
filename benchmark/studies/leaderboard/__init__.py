"""``slewbench leaderboard``: every law over the case library, against the committed optima.

Conventions: costs J = integral M.M dt over [0, T] in N^2 m^2 s; ``gap = (J_M - J*)/J*``
(:func:`solvers.core.gap.relative_gap`, with the cost floor of :func:`solvers.core.gap.cost_floor`)
as a fraction in the JSON and CSV files and in percent in the Markdown; terminal errors in deg
and deg/s.

What it does
------------
1. Reads the library (:func:`benchmark.cases.library.load_library`): every case file must hash to
   the ``case_sha256`` of its reference row, and reference.csv and reference.json must agree;
   otherwise it stops with one line naming reference.csv and the row's field (exit 2).
2. Runs the laws on every case through the sweep machinery (:func:`benchmark.sweep.run_sweep`:
   the batched simulator, local processes or Dask, one part file per case, a progress bar,
   resumable after any interruption). The sweep's own files go to ``DIR/sweep/``.
3. Takes J* from the reference table, not from a solve. ``--resolve-optimum`` makes the sweep
   solve the optimum again and each law's *matched* optimum (the optimum to the terminal state
   the law reached), which gives ``gap_matched`` and the re-solved J* beside the committed
   one; without it ``gap_matched`` is not computed (a matched optimum is one certified solve
   per law and case, a few seconds each).
4. Writes ``DIR/leaderboard.md``, ``leaderboard.json`` and ``leaderboard.csv`` (atomically,
   with the code version, the reference table's sha256, every case hash and the options):
   per law, over all cases and per category, the median, 90th percentile and worst (largest)
   ``gap`` and ``gap_matched`` and the number of failures (a law that diverged or raised).

A negative gap is a law that spent less than J* because it missed the target state; its
``gap_matched`` (with ``--resolve-optimum``) compares it with the optimum to the state it
reached.

The package's modules: :mod:`~benchmark.studies.leaderboard.nominal` (this leaderboard),
:mod:`~benchmark.studies.leaderboard.robust` (``--uncertainty standard``: the laws when they
do not know the body) and :mod:`~benchmark.studies.leaderboard.command` (the command line);
the tables both write are :mod:`benchmark.report.leaderboard_tables`.
"""

from .command import add_parser
from .nominal import OUTPUT_FILES, leaderboard_tables, rank_key, ranking_markdown, run_leaderboard

__all__ = ["add_parser", "run_leaderboard", "leaderboard_tables", "rank_key",
           "ranking_markdown", "OUTPUT_FILES"]
