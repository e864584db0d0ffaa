# @package _global_
# Fig. 13 of the paper: every detector on the corrupted test set (one random photometric
# corruption per image, severity 1-3).
#   python -m benchbench -m experiment=fig13
defaults:
  # the paper's detectors as they are (the default pipeline adds the patch refiner)
  - override /refiner: none
  - override /dataset: synthetic_stills
  - override /corruption: mixed
  - override /tracker: none

hydra:
  sweeper:
    params:
      detector: lightpointnet,poseresnet,receptionnet,blazepose,template_line
