"""Experiments: run configurations, the paper reproduction, sweeps, storage and reports."""
