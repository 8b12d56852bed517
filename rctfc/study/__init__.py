"""Helpers of the studies, which are sweeps (sweeps/paper_mc.yaml, sweeps/ratestudy.yaml via rctfc.sweep):
one in-process scalar flight with metrics (common.py), the scalar reference draws (montecarlo.py), the
controller's stability verdict per rate and the recommended g_tau (ratestudy.py)."""
