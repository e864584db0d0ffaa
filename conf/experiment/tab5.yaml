# @package _global_
# Tab. 5 of the paper: parameters, MACs, FLOPs and speed of every learned detector per backend.
#   python -m benchbench -m experiment=tab5
#   python -m benchbench.report results --table tab5
defaults:
  # the paper's detectors as they are (the default pipeline adds the patch refiner)
  - override /refiner: none

limit: 64

hydra:
  sweeper:
    params:
      detector: lightpointnet,poseresnet,receptionnet,blazepose
      backend: pytorch,onnxruntime,tensorrt
