"""The paper's figures (Figs 3-13, and slewbench's own Figs 10b and 14) from slewbench runs,
with matplotlib's object API.

Every figure is a :class:`matplotlib.figure.Figure` drawn on an Agg canvas: no pyplot, no
``matplotlib.use``, no global state. :func:`make_figures` writes each one as PNG (and PDF when
asked) and returns the paths.

Inputs are the outcomes of :func:`benchmark.run.run_case` keyed by case name (``paper-1``,
``paper-2``, ``paper-3``): each holds the simulation results of the laws (histories on the
sample grid), the optimum (dense collocation trajectory) and the case.

Conventions: attitudes compared by eigen-angle (deg), rates in deg/s, accelerations in deg/s^2,
time in s from the start of the slew (the paper's plots start the slew at 10 s; Figs 9-12 show
that paper clock on a second axis). After T every trajectory coasts torque-free
(``docs/interpretation.md``); the near-T figures show that coast up to T + dt. :func:`caption`
gives each figure's caption for REPORT.md ("Figure 9 (paper Fig. 9): what is plotted -- case,
clock, the claims it tests and their verdicts"). Body axes are drawn in inertial components, ``R(q) e_z`` (q inertial to body).


The package's modules: :mod:`~benchmark.report.figures.common` (styles, the Agg figure, the
trajectories and their coast, Jr, PNG writing), :mod:`~benchmark.report.figures.paper` (the
paper's figures, :func:`make_figures`), :mod:`~benchmark.report.figures.captions` (their
captions for REPORT.md) and
:mod:`~benchmark.report.figures.studies` (time histories, the actuator-limit study, the
leaderboard's Pareto plot).
"""

from .common import save_png
from .captions import CAPTIONS, caption
from .paper import FIGURES, STUDY_FIGURES, make_figures
from .studies import history_figure, pareto_figure, torque_limit_figure, write_torque_limit_figure

__all__ = ["make_figures", "FIGURES", "STUDY_FIGURES", "caption", "CAPTIONS",
           "torque_limit_figure", "write_torque_limit_figure", "history_figure", "save_png",
           "pareto_figure"]
