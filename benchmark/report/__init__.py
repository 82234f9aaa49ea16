"""Reports: the figures, the result tables and the paper notes the documents are generated from.

- :mod:`~benchmark.report.figures`: every figure (matplotlib, Agg);
- :mod:`~benchmark.report.tables`: the result table of a run as text, Markdown and LaTeX;
- :mod:`~benchmark.report.paper_notes`: errata, interpretations and verified equations, and the
  generated blocks of README.md and docs/.
"""
