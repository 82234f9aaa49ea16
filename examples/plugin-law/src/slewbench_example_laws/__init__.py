"""Example slewbench plug-in: one guidance law written against the public law contract."""

from .pd import EigenAxisPD

__all__ = ["EigenAxisPD"]
