"""Studies: what runs the laws over many cases or draws and summarises them.

- :mod:`~benchmark.studies.sensitivity`: one parameter of a case varied (``slewbench
  sensitivity``);
- :mod:`~benchmark.studies.noise`: the attitude-only laws under star-tracker noise;
- :mod:`~benchmark.studies.paper`: the studies behind REPORT.md's verdicts;
- :mod:`~benchmark.studies.reproduce`: the paper's reproduction (``slewbench reproduce``);
- :mod:`~benchmark.studies.uncertainty` and :mod:`~benchmark.studies.robustness`: the laws
  when they do not know the body (``slewbench robustness``);
- :mod:`~benchmark.studies.claims`: the paper's claims measured, with their verdicts;
- :mod:`~benchmark.studies.leaderboard`: the laws ranked over the case library, nominal and
  under uncertainty (``slewbench leaderboard``).
"""
