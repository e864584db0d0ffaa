"""The torch-free kernel every stage shares: contracts, registry, config, keypoints, frames, plausibility rules, paths."""
