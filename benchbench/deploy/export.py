"""ONNX export of a learned detector's network (decode included), cached by a hash of its weights.

The exported graph takes `input` (float32 N×3×H×W, as preprocess() gives it, or the uint8 N×H×W×3
crops for a network that `takes_crops`, such as an ImageInput; N is dynamic) and returns `points`
(float32 N×3×2 pixels), so ONNX Runtime and TensorRT return points as PyTorch does.
A cached file that is not a well-formed ONNX model is rebuilt.
"""

from __future__ import annotations

import inspect
import warnings
from pathlib import Path
from typing import Mapping

import torch
from torch import nn

from benchbench.core.hashing import KEY_CHARS, Digest
from benchbench.core.paths import atomic_path, cache_dir
from benchbench.deploy.image_input import ImageInput

INPUT_NAME = "input"
OUTPUT_NAME = "points"
DEFAULT_OPSET = 17


def source_files(network: nn.Module) -> list[Path]:
    """The source files defining the classes of a network's modules (their forward code), sorted."""
    files = set()
    for module in network.modules():
        try:
            files.add(Path(inspect.getsourcefile(type(module)) or ""))
        except TypeError:  # classes defined without a file (built-ins)
            continue
    return sorted(f for f in files if f.is_file())


def network_hash(network: nn.Module) -> str:
    """Hex sha256 of a network's class, structure, the code of its modules, torch's version and every tensor."""
    cls = type(network)
    digest = Digest(f"{cls.__module__}.{cls.__qualname__}\n{network!r}\ntorch {torch.__version__}\n")
    # the forward code (a decode, a rewrite) changes the exported graph without changing any weight
    for path in source_files(network):
        digest.add_file(path)
    for name, tensor in network.state_dict().items():
        value = tensor.detach().cpu().contiguous()
        digest.add(f"{name}:{value.dtype}:{tuple(value.shape)}\n")
        digest.add(value.reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hex()


def onnx_path(network: nn.Module, input_size: tuple[int, int], opset: int = DEFAULT_OPSET) -> Path:
    """Where the export of this network (by weights hash), input size and opset is cached."""
    width, height = input_size
    name = f"{type(network).__name__}-{network_hash(network)[:KEY_CHARS]}-{width}x{height}-opset{opset}.onnx"
    return cache_dir() / "onnx" / name


HASH_KEY = "benchbench.network_hash"
"""Metadata key of an exported model holding network_hash() of the network it was exported from."""


def usable_onnx(path: Path, expected_hash: str | None = None, key: str = HASH_KEY) -> bool:
    """Whether a cached file exists, is a well-formed ONNX model and (where given) holds `expected_hash` under the
    metadata `key` (the network it was exported from, by default)."""
    import onnx

    if not path.is_file():
        return False
    try:
        onnx.checker.check_model(str(path))
        metadata = {prop.key: prop.value for prop in onnx.load(str(path), load_external_data=False).metadata_props}
    except Exception:  # onnx raises decode, checker and validation errors of several types
        return False
    # the file name holds a prefix of the hash only, and anyone who can write the cache can name a file so
    return expected_hash is None or metadata.get(key) == expected_hash


def export_onnx(network: nn.Module, input_size: tuple[int, int] = (256, 256), opset: int = DEFAULT_OPSET,
                extra_inputs: Mapping[str, torch.Tensor] | None = None) -> Path:
    """The ONNX file of an eval-mode network taking N×3×H×W, or N×H×W×3 uint8 where it `takes_crops` (input_size is
    W, H); exported once per weights hash. `extra_inputs` names further inputs after it by example tensors, batch first
    (a refiner's coarse points)."""
    import onnx

    digest = network_hash(network)
    target = onnx_path(network, input_size, opset)
    # a cached file that does not load (truncated, edited) or holds another network is exported again, not trusted
    if usable_onnx(target, digest):
        return target
    width, height = input_size
    example = ImageInput.example(input_size) if getattr(network, "takes_crops", False) else torch.zeros(1, 3, height, width)
    extras = dict(extra_inputs or {})
    was_training = network.training
    try:
        network.eval()
        with warnings.catch_warnings(), atomic_path(target) as tmp:
            # the TorchScript exporter is deprecated in favour of dynamo, which needs onnxscript (not a dependency)
            warnings.simplefilter("ignore")
            torch.onnx.export(
                network,
                (example, *extras.values()),
                str(tmp),
                dynamo=False,
                input_names=[INPUT_NAME, *extras],
                output_names=[OUTPUT_NAME],
                dynamic_axes={name: {0: "batch"} for name in (INPUT_NAME, *extras, OUTPUT_NAME)},
                opset_version=opset,
            )
            model = onnx.load(str(tmp))
            onnx.helper.set_model_props(model, {HASH_KEY: digest})
            onnx.save(model, str(tmp))
    finally:
        network.train(was_training)
    return target
