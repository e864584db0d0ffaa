# @package _global_
# Fig. 13 (a) against (b): LightPointNet trained without and with corruptions, on clean and corrupted stills.
#   python -m benchbench -m experiment=fig13ab
defaults:
  # the paper's detectors as they are (the default pipeline adds the patch refiner)
  - override /refiner: none
  - override /dataset: synthetic_stills
  - override /tracker: none

hydra:
  sweeper:
    params:
      detector: lightpointnet_clean,lightpointnet
      corruption: none,mixed
