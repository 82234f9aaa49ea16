"""Studies: what runs the laws over many cases or draws and summarises them.

- :mod:`~benchmark.studies.sensitivity`: one parameter of a case varied (``slewbench
  sensitivity``);
- :mod:`~benchmark.studies.noise`: the attitude-only laws under star-tracker noise;
- :mod:`~benchmark.studies.paper`: the studies behind REPORT.md's verdicts;
- :mod:`~benchmark.studies.reproduce`: the paper's reproduction (``slewbench reproduce``);
- :mod:`~benchmark.studies.uncertainty` and :mod:`~benchmark.studies.robustness`: the laws
  when they do not know the body (``slewbench robustness``);
- :mod:`~benchmark.studies.leaderboard` and :mod:`~benchmark.studies.robust_leaderboard`: the
  laws ranked over the case library (``slewbench leaderboard``).
"""
