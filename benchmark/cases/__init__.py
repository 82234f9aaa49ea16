"""Cases: reading and writing case files, the seeded random and stress families, the library.

- :mod:`~benchmark.cases.casefile`: the case-file schema, reading and validating a file, and
  resolving a case name to its file;
- :mod:`~benchmark.cases.random_cases`: the seeded random family;
- :mod:`~benchmark.cases.stress_cases`: the stress shapes and the eigen-axis cost;
- :mod:`~benchmark.cases.library`: slewbench library v1 (``cases/library/``).
"""
