"""The training program (`python -m benchbench.train`): detectors, the RoI network and refiners, on benchbench.training."""
