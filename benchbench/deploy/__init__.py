"""Deployment of learned detectors: ONNX export, the transposed-convolution rewrite, int8 quantisation."""
