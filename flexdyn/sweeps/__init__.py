"""Shipped sweep files (``flexdyn sweep NAME``); see :mod:`flexdyn.sweep.spec` for the format."""
