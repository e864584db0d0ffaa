"""Metrics: pure functions of predictions, ground truth and meta."""
