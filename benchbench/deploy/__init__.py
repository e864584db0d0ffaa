"""Deployment of learned detectors: ONNX export, the normalisation folded in, the transposed-convolution rewrite, int8 quantisation."""
