"""The re-make of every committed result, piece by piece (python -m experiments.campaign; plan.py)."""
