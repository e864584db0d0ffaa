"""The training program (`python -m benchbench.train`): detectors and the RoI network."""
