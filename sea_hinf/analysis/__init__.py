"""Analyses of a designed controller beyond the paper: timing, passivity, robustness."""
