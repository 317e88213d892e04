"""Experiments: training runs, evaluations and recordings, one module each."""
