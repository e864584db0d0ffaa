# @package _global_
# The paper's pipeline: LightPointNet's points as they are, without a refiner.
#   python -m benchbench pipeline=paper
defaults:
  - override /detector: lightpointnet
  - override /refiner: none
