"""``slewbench robustness``: the laws when they do not know the body exactly (seeded draws).

    slewbench robustness paper-1 paper-3 --laws lagrange,osculating,osculating-fd \\
        --inertia-error 0,0.02,0.05,0.1 --noise-arcsec 10 --draws 256 --seed 1 --out DIR

Every draw keeps the case's body as the **truth** (what both simulators integrate and what the
certified optimum is solved for, once per case, shared by every draw) and gives the laws a
**model** of it (:mod:`solvers.core.case`, *Truth and model*) drawn with the 1-sigma errors
``--inertia-error`` (relative; principal moments and axes), ``--bias-error`` (N m s),
the truth's actuator error ``--actuator-scale`` (relative) and
``--actuator-misalignment-deg``, and the star-tracker noise ``--noise-arcsec`` of the loop.
How each draw is made, exactly: :mod:`benchmark.studies.uncertainty`. ``--inertia-error`` takes a
comma-separated list: one **level** per value, the other errors the same, the same draws
(common random numbers) at every level, for every law and every case.

Per (case, level, law) the study reports, over its ``N`` draws:

* ``completion``: the share of draws that completed the slew (:mod:`solvers.core.completion`:
  within 0.1 deg of qT and 0.1 deg/s of wT at T, against the **true** target);
* ``gap = (J_M - J*)/J*`` against the true body's certified optimum and ``gap_matched``
  against the optimum to the terminal state the draw reached (re-solved per draw,
  :func:`solvers.optimal_control.optimum_sensitivity.resolve_J`, as the noise study does;
  ``--no-matched-gap`` skips it): their median, 90th and 99th percentiles (numpy's linear
  interpolation) and worst (largest) over the **completed** draws, the rule of the
  leaderboard (a law that misses the target spends less than J* and must not win by it);
* ``gap_all``: the gap over every draw that ended (status ok), completed or not (what a law
  that never completes a case spends: paper-3's Lagrange law misses the target rate by
  0.39 deg/s with an exact model);
* ``err_T_deg``, ``rate_err_T_deg_s`` (terminal attitude and rate errors) and
  ``peak_torque`` (N m): the same statistics over every draw that ended.

A level without any error is the nominal case, the same for every draw: it runs once (its
row has ``draws = 1``), the reference the other levels degrade from.

Draws run batched: the draws of one (case, level, law) are split into parts of
:data:`DRAWS_PER_PART`, each one batch of :func:`solvers.simulators.batch.simulate_batch`
(every batch member its own model, actuator error and noise stream), on local worker
processes or a Dask cluster (the executors of :mod:`benchmark.sweep`). Each part is stored as
it completes (``DIR/parts/``, atomically): a rerun of the same command resumes, and the part
boundaries do not depend on the number of workers, so the numbers do not either. The same
seed gives the same numbers.

Output (atomically written, with the code version, the case hashes and every setting):
``DIR/robustness.md``, ``robustness.csv`` (one row per case, level and law),
``robustness.json`` (the rows and every setting), ``robustness_draws.json`` (every draw's
metrics and perturbation, compact) and a figure per case,
``robustness_<case>.png`` (box plots of the gap and the terminal errors per law and level).

The package's modules, one job each:

- :mod:`~benchmark.studies.robustness.metrics`: the statistics of a row from per-draw records;
- :mod:`~benchmark.studies.robustness.worker`: what a worker process does with a part;
- :mod:`~benchmark.studies.robustness.parts`: the part engine (plan, run and resume, collect),
  shared with the robust leaderboard;
- :mod:`~benchmark.studies.robustness.study`: the study (:func:`run_robustness`);
- :mod:`~benchmark.studies.robustness.report`: the files it writes;
- :mod:`~benchmark.studies.robustness.command`: ``slewbench robustness``.
"""

from .command import add_parser, levels_from_args
from .metrics import METRICS, STATS, statistics, summarize_draws
from .parts import DRAWS_PER_PART, Part, collect, plan_parts, run_parts
from .report import OUTPUT_FILES, robustness_figure, robustness_markdown, write_robustness
from .study import DEFAULT_LAWS, run_robustness
from .worker import evaluate_part

__all__ = ["add_parser", "run_robustness", "run_parts", "evaluate_part", "statistics",
           "robustness_markdown", "robustness_figure", "DRAWS_PER_PART", "METRICS", "STATS",
           "OUTPUT_FILES", "DEFAULT_LAWS", "levels_from_args", "summarize_draws", "Part",
           "collect", "plan_parts", "write_robustness"]
