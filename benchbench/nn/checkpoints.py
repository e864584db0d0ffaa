"""Saving and loading trained networks with the metadata that says what they are.

A checkpoint is one torch file holding {"meta": CheckpointMeta as a dict, "state_dict": ...}
and, for the training's own resume file, the optimiser, scheduler and RNG states. Loading
reads tensors and plain data only (a file carrying any other pickled object is refused, and
its payload never runs), checks that the checkpoint was made for the same network class and
input shape, and refuses it with a message naming both otherwise.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import nn
from benchbench.core.hashing import file_fingerprint
from benchbench.core.paths import atomic_path, cache_dir
from benchbench.nn.safe_load import load_weights_only

FORMAT_VERSION = 1


class CheckpointMismatch(ValueError):
    """A checkpoint made for another network or input shape than the one loading it."""


@dataclass
class CheckpointMeta:
    """What a checkpoint is: which plugin, network and data made it, and how well it did."""

    plugin: str
    """The name of the plugin the weights are for (a detector's, or a RoI locator's)."""
    network_class: str
    input_shape: tuple[int, int, int]
    config: dict[str, Any] = field(default_factory=dict)
    """The network's config (a detector's Config dataclass as a dict, a RoI network's anchors)."""
    data_fingerprint: str = ""
    """Content hash of the training and validation data."""
    epochs: int = 0
    """Epochs trained when this checkpoint was written."""
    val_metrics: dict[str, float] = field(default_factory=dict)
    train: dict[str, Any] = field(default_factory=dict)
    """The training config (profile, schedule, seed, augmentation) and command."""
    storage_dtype: str = "float32"
    axis: str = "detector"
    """The plugin axis: 'detector' or 'roi'."""
    format_version: int = FORMAT_VERSION


def network_class_name(network: nn.Module) -> str:
    """'module.ClassName' of a network, as recorded in checkpoints."""
    cls = type(network)
    return f"{cls.__module__}.{cls.__qualname__}"


def _atomic_torch_save(obj: Any, path: Path) -> None:
    """torch.save to a temporary file beside `path`, then rename, so a reader never sees half a file."""
    with atomic_path(path) as tmp:
        torch.save(obj, tmp)


def stored_weights(state_dict: dict[str, torch.Tensor], half: bool) -> dict[str, torch.Tensor]:
    """A detached CPU copy of a state dict, its floating-point tensors in fp16 if `half`."""
    return {k: (v.detach().to(torch.float16) if half and v.is_floating_point() else v.detach()).cpu().clone()
            for k, v in state_dict.items()}


def save_checkpoint(path: str | Path, network: nn.Module, meta: CheckpointMeta, half: bool = False,
                    **state: Any) -> Path:
    """Write network weights (fp16 storage if `half`) with their metadata, plus any resume `state`."""
    weights = stored_weights(network.state_dict(), half)
    meta.storage_dtype = "float16" if half else "float32"
    meta.network_class = network_class_name(network)
    payload = {"meta": asdict(meta), "state_dict": weights, **state}
    target = Path(path)
    _atomic_torch_save(payload, target)
    return target


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The raw checkpoint dict; a clear error where the file is missing or not a checkpoint."""
    target = Path(path)
    if not target.is_file():
        raise FileNotFoundError(f"checkpoint {target} does not exist")
    payload = load_weights_only(target)
    if not isinstance(payload, dict) or "meta" not in payload or not isinstance(payload.get("state_dict"), dict):
        raise CheckpointMismatch(f"{target} is not a benchbench checkpoint (no 'meta' and 'state_dict' object)")
    return payload


def checkpoint_meta(payload: dict[str, Any]) -> CheckpointMeta:
    """The metadata of a checkpoint dict as a CheckpointMeta."""
    meta = dict(payload["meta"])
    meta["input_shape"] = tuple(meta["input_shape"])
    if "detector" in meta:  # files written before RoI networks shared the format name their plugin so
        meta["plugin"] = meta.pop("detector")
    return CheckpointMeta(**meta)


def load_into(network: nn.Module, path: str | Path, input_shape: tuple[int, int, int],
              grow: bool = False) -> CheckpointMeta:
    """Load a checkpoint into `network` (as float32), refusing one of another network class or input shape.

    With `grow`, a checkpoint of the network's `grows_from` class is accepted too: its weights
    fill the parameters the two share, and the network's own additions keep their initial values
    (or what its `after_growing()` makes of them).
    """
    payload = read_checkpoint(path)
    try:
        meta = checkpoint_meta(payload)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:  # a 'meta' of other keys or types
        raise CheckpointMismatch(f"checkpoint {path} has no usable 'meta' ({type(exc).__name__}: {exc})") from None
    expected = network_class_name(network)
    parent = getattr(type(network), "grows_from", None)
    growing = grow and parent is not None and meta.network_class == f"{parent.__module__}.{parent.__qualname__}"
    if meta.network_class != expected and not growing:
        raise CheckpointMismatch(
            f"checkpoint {path} holds a {meta.network_class} ({meta.axis} {meta.plugin!r}), "
            f"not the {expected} this detector needs"
        )
    if tuple(meta.input_shape) != tuple(input_shape):
        raise CheckpointMismatch(
            f"checkpoint {path} was trained for input {tuple(meta.input_shape)}, not {tuple(input_shape)}"
        )
    reference = network.state_dict()
    unknown = sorted(set(payload["state_dict"]) - set(reference))
    if growing and unknown:
        raise CheckpointMismatch(f"checkpoint {path} has weights {unknown[:3]} that {expected} does not")
    try:
        weights = {k: v.to(reference[k].dtype) if k in reference else v for k, v in payload["state_dict"].items()}
        network.load_state_dict(weights, strict=not growing)
    except (RuntimeError, AttributeError, TypeError) as exc:  # torch's missing, unexpected or misshapen tensors
        said = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        raise CheckpointMismatch(f"checkpoint {path} does not fit {expected}: {said[:400]}") from None
    if growing and hasattr(network, "after_growing"):
        network.after_growing()
    return meta


def portable(value: Any, prefixes: dict[str, str]) -> Any:
    """`value` (JSON-like) with the folders `prefixes` names (absolute paths) in its strings replaced by their
    placeholders, longest first."""
    if isinstance(value, dict):
        return {k: portable(v, prefixes) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(portable(v, prefixes) for v in value)
    if isinstance(value, str):
        for prefix in sorted(prefixes, key=len, reverse=True):
            value = prefixes[prefix] if value == prefix else value.replace(prefix + "/", prefixes[prefix] + "/")
    return value


def export_weights(source: str | Path, target: str | Path, half: bool = True) -> Path:
    """Copy a checkpoint's weights and metadata (no optimiser state) to `target`, fp16 if `half`; the folders of the
    training machine in its metadata (the cache, the home folder) become <cache> and ~, so shipped weights name
    none of them."""
    payload = read_checkpoint(source)
    weights = stored_weights(payload["state_dict"], half)
    meta = portable(dict(payload["meta"]), {str(cache_dir().resolve()): "<cache>", str(Path.home()): "~"})
    meta["storage_dtype"] = "float16" if half else meta.get("storage_dtype", "float32")
    out = Path(target)
    _atomic_torch_save({"meta": meta, "state_dict": weights}, out)
    return out


def main(argv: list[str] | None = None) -> int:
    """`show PATH` prints a checkpoint's metadata; `export SRC DST [--fp32]` writes shippable weights."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m benchbench.nn.checkpoints", description=main.__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    show = sub.add_parser("show", help="print the metadata of a checkpoint")
    show.add_argument("path")
    export = sub.add_parser("export", help="weights + metadata only (fp16 unless --fp32), e.g. for plugins/detectors/weights/")
    export.add_argument("source")
    export.add_argument("target")
    export.add_argument("--fp32", action="store_true", help="keep float32 storage")
    args = parser.parse_args(argv)
    try:
        return run_command(args)
    except (FileNotFoundError, ValueError) as exc:  # CheckpointRefused and CheckpointMismatch are ValueErrors
        print(f"benchbench.nn.checkpoints: {exc}", file=sys.stderr)
        return 1


def run_command(args: Any) -> int:
    """Carry out one parsed `show` or `export` command."""
    import json

    if args.command == "show":
        print(json.dumps(asdict(checkpoint_meta(read_checkpoint(args.path))), indent=1, default=str))
    else:
        out = export_weights(args.source, args.target, half=not args.fp32)
        print(f"{out} ({out.stat().st_size / 2**20:.1f} MiB, sha256 {file_fingerprint(out)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
