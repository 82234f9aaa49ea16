"""Closed-loop simulators of the laws: the adaptive per-case reference (simulate)
and the batched fixed-step one (batch). numpy and scipy only.
"""
