"""Sweeps: many closed-loop flights from one spec (rctfc.sweep.spec), batched (rctfc.batch)."""
