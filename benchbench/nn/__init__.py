"""Network building blocks shared by the learned detectors."""
