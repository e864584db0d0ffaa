"""python -m benchbench.plots.corruptions: look at the corruption plugins (grid: the paper's Fig. 6)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from benchbench.core.config import build_plugin
from benchbench.core.registry import PluginError, get_plugin_class, names

SEVERITIES = (1, 3, 5)
GRID_PARAMS: dict[str, dict[str, Any]] = {"random_crop": {"stay_inside_image": False}}
"""Config overrides for the grid: a crop is no larger than the output, so random_crop pads."""
DATASET_PARAMS: dict[str, dict[str, Any]] = {
    "synthetic_stills": {"n_scenes": 12, "crops_per_scene": 1, "split": "test", "workers": 1},
}
"""Defaults under --dataset-param: generate a few scenes only, not the full benchmark set."""


def default_names() -> list[str]:
    """Every installed corruption but none and mixed: the paper's photometric ones first, in
    Fig. 6 order (the default members of `mixed`), then the geometric ones, then any others."""
    photometric = [m for m in get_plugin_class("corruption", "mixed").Config().members if isinstance(m, str)]
    installed = [n for n in names("corruption") if n not in ("none", "mixed")]
    first = [n for n in (*photometric, "hflip", "rotation", "perspective", "random_crop") if n in installed]
    return first + [n for n in installed if n not in first]


def parse_value(text: str) -> Any:
    """A command-line value as YAML would read it (numbers, booleans, lists), else the string."""
    from omegaconf import OmegaConf

    return OmegaConf.create({"v": text}).v if not text.startswith(("[", "{")) else OmegaConf.to_object(OmegaConf.create(f"v: {text}")).get("v")


def dataset_crop(name: str, params: dict[str, Any], index: int) -> tuple[np.ndarray, np.ndarray | None]:
    """The image and keypoints of sample `index` of a dataset plugin."""
    dataset = build_plugin("dataset", {"name": name, **DATASET_PARAMS.get(name, {}), **params})
    for position, sample in enumerate(dataset):
        if position == index:
            return sample.image, sample.keypoints
    raise IndexError(f"dataset {name!r} has no sample {index}")


def source_image(args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray | None, str]:
    """The crop to corrupt: --image if given, else --sample of --dataset, else a drawn sketch."""
    if args.image:
        bgr = cv2.imread(str(args.image), cv2.IMREAD_COLOR)
        if bgr is None:
            raise SystemExit(f"benchbench.plots.corruptions: cannot read image {args.image}")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), None, str(args.image)
    params = dict(kv.split("=", 1) for kv in args.dataset_param)
    try:
        image, keypoints = dataset_crop(args.dataset, {k: parse_value(v) for k, v in params.items()}, args.sample)
        return image, keypoints, f"sample {args.sample} of dataset {args.dataset}"
    except (PluginError, IndexError) as exc:
        from benchbench.plots.scene_sketch import sketch_wheel_rail

        print(f"benchbench.plots.corruptions: dataset {args.dataset!r} unavailable ({exc}); using a drawn sketch", file=sys.stderr)
        image, keypoints = sketch_wheel_rail(256, seed=args.seed)
        return image, keypoints, "drawn sketch (benchbench.plots.scene_sketch)"


def write_png(image: np.ndarray, path: Path, colours: int) -> None:
    """Save an RGB image as PNG, as a palette of `colours` colours where colours > 0 (noise
    tiles make full-colour grids several MB; 256 colours look the same at a third of the size)."""
    if colours <= 0:
        if not cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9]):
            raise SystemExit(f"benchbench.plots.corruptions: cannot write {path}")
        return
    from PIL import Image  # pillow comes with matplotlib

    Image.fromarray(image).quantize(min(colours, 256), method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def grid(args: argparse.Namespace) -> int:
    """Write the PNG grid of every corruption at the chosen severities."""
    from benchbench.plots.corruptions_grid import render_grid

    image, keypoints, origin = source_image(args)
    chosen = args.names or default_names()
    picture = render_grid(image, keypoints, chosen, args.severities, args.seed, args.cell, args.groups, GRID_PARAMS)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_png(picture, args.out, args.colours)
    size_kb = args.out.stat().st_size / 1024
    print(f"wrote {args.out} ({picture.shape[1]}×{picture.shape[0]} px, {size_kb:.0f} KiB): "
          f"{len(chosen)} corruptions × severities {list(args.severities)} on {origin}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run the chosen subcommand."""
    parser = argparse.ArgumentParser(prog="python -m benchbench.plots.corruptions", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    sub = commands.add_parser(
        "grid",
        help="write a PNG grid of corruptions × severities on one crop",
        description="Write a PNG with every corruption (or --names) at --severities on one crop: the "
        "--sample of --dataset (a crop with its keypoints, marked on the geometric rows), or "
        "--image, or a drawn sketch where the dataset cannot be built. Each row uses one seed, so "
        "the same random draw is shown growing stronger.",
    )
    sub.add_argument("--out", type=Path, default=Path("docs/images/corruptions.png"), help="PNG to write (default: %(default)s)")
    sub.add_argument("--image", type=Path, help="corrupt this image file instead of a dataset sample")
    sub.add_argument("--dataset", default="synthetic_stills", help="dataset plugin giving the crop (default: %(default)s)")
    sub.add_argument("--dataset-param", action="append", default=[], metavar="KEY=VALUE",
                     help="a field of the dataset's config, repeatable (synthetic_stills defaults to "
                     "a small test set: n_scenes=12 crops_per_scene=1 split=test)")
    sub.add_argument("--sample", type=int, default=0, help="which sample of the dataset (default: %(default)s)")
    sub.add_argument("--names", nargs="+", help="corruptions to show (default: all but none and mixed)")
    sub.add_argument("--severities", nargs="+", type=int, default=list(SEVERITIES), help="default: 1 3 5")
    sub.add_argument("--seed", type=int, default=0, help="seed of the random draws (default: %(default)s)")
    sub.add_argument("--cell", type=int, default=160, help="side of one tile in pixels (default: %(default)s)")
    sub.add_argument("--groups", type=int, default=2, help="side-by-side columns of rows (default: %(default)s)")
    sub.add_argument("--colours", type=int, default=256, help="palette size of the PNG, 0 for full colour (default: %(default)s)")
    sub.set_defaults(run=grid)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
