"""python ort_emulated.py INPUTS.npy MODEL.onnx...: each model's outputs on the inputs, saved as MODEL.onnx.npy.

Run under qemu-x86_64 -cpu EPYC, ONNX Runtime picks the kernels of an AVX2 CPU without VNNI."""

from __future__ import annotations

import sys

import numpy as np
import onnxruntime as ort

if __name__ == "__main__":
    inputs = np.load(sys.argv[1])
    for model in sys.argv[2:]:
        session = ort.InferenceSession(model, providers=["CPUExecutionProvider"])
        np.save(f"{model}.npy", session.run(None, {session.get_inputs()[0].name: inputs})[0])
