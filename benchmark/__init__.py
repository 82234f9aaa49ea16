"""slewbench front end: case files, metrics, runs, tables and the command line."""

from solvers import __version__

__all__ = ["__version__"]
