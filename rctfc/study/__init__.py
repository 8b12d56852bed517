"""Offline studies on the in-process closed loop: Monte Carlo over plant parameters (montecarlo.py) and
control rate vs RCT gains (ratestudy.py). Figures need matplotlib (the optional extra `plot`)."""
