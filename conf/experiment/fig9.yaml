# @package _global_
# Fig. 9 of the paper: every detector on the clean synthetic test stills.
#   python -m benchbench -m experiment=fig9
defaults:
  # the paper's detectors as they are (the default pipeline adds the patch refiner)
  - override /refiner: none
  - override /dataset: synthetic_stills
  - override /corruption: none
  - override /tracker: none

hydra:
  sweeper:
    params:
      detector: lightpointnet,poseresnet,receptionnet,blazepose,template_line
