# @package _global_
# Tab. 4 of the paper: implausible detections on the six synthetic sequences, LightPointNet
# against the classical baseline, with each tracker: none (the detections themselves), the rule
# engine, the Kalman tracker, and frame_flow and frame_anchor, which see the frames too.
#   python -m benchbench -m experiment=tab4
defaults:
  # the paper's detectors as they are (the default pipeline adds the patch refiner)
  - override /refiner: none
  - override /dataset: synthetic_sequences

hydra:
  sweeper:
    params:
      detector: lightpointnet,template_line
      tracker: rule_engine,kalman,frame_flow,frame_anchor,none
