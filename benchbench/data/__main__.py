"""`python -m benchbench.data`: generate the synthetic data, draw a contact sheet, write a clip."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from itertools import islice

from benchbench.core.camera import FPS
from benchbench.core.config import build_plugin
from benchbench.core.paths import cache_dir
from benchbench.data.pictures import contact_sheet, write_clip, write_sheet
from benchbench.data.synthetic.params import BACKGROUNDS
from benchbench.data.synthetic.sequences import SEQUENCES
from benchbench.data.synthetic.stills import SPLITS, StillsSpec, generate_stills


def _generate(args: argparse.Namespace) -> int:
    """Generate (or find in the cache) the synthetic stills and print their folder."""
    spec = StillsSpec(
        n_scenes=args.n_scenes, crops_per_scene=args.crops_per_scene, split_ratios=list(args.split_ratios),
        seed=args.seed, mm_per_px_min=args.mm_per_px[0], mm_per_px_max=args.mm_per_px[1],
        backgrounds=list(args.backgrounds),
    )
    folder = generate_stills(spec, args.cache_dir, args.workers, kind=args.kind, splits=args.split or SPLITS)
    print(folder)
    return 0


def _sheet(args: argparse.Namespace) -> int:
    """Write a PNG contact sheet of crops and full frames with their points drawn."""
    if args.root:
        base = {"name": "labelme", "root": str(args.root), "split": args.split}
        crops = build_plugin("dataset", base)
        frames = build_plugin("dataset", {**base, "suffix": "full"}) if args.frames else []
    else:
        base = {"name": "synthetic_stills", "n_scenes": args.n_scenes, "seed": args.seed, "split": args.split,
                "cache_dir": str(args.cache_dir or "")}
        crops = build_plugin("dataset", base)
        frames = build_plugin("dataset", {**base, "kind": "full"})
    # one crop per scene first, so the sheet shows as many scenes as it can
    chosen = sorted(crops, key=lambda s: (s.meta.extra.get("crop", 0), s.meta.frame))[: args.crops]
    sheet = contact_sheet(chosen, list(islice(iter(frames), args.frames)), columns=args.columns,
                          frame_scale=args.frame_scale, crop_scale=args.crop_scale)
    out = args.out or cache_dir(args.cache_dir) / "pictures" / "contact_sheet.png"
    print(write_sheet(Path(out), sheet))
    return 0


def _clip(args: argparse.Namespace) -> int:
    """Write a short clip of one synthetic sequence with its ground-truth points drawn."""
    dataset = build_plugin("dataset", {
        "name": "synthetic_sequences", "sequence": args.sequence, "frames_limit": args.frames, "kind": args.kind,
        "cache_dir": str(args.cache_dir or ""), "format": "video",
    })
    out = args.out or cache_dir(args.cache_dir) / "pictures" / f"{args.sequence}_{args.kind}.mp4"
    count = write_clip(Path(out), dataset, fps=FPS, scale=2.0 if args.kind == "crop" else 0.5)
    print(f"{out} ({count} frames)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The command line of `python -m benchbench.data`."""
    parser = argparse.ArgumentParser(prog="python -m benchbench.data", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    gen = commands.add_parser(
        "generate", help="render the synthetic stills (full frames + RoI crops, LabelMe layout) into the cache",
        description="Render the synthetic stills into <cache>/synthetic/stills-<hash>/<split>/ (reused if present).",
    )
    gen.add_argument("--n-scenes", type=int, default=767, help="scenes (full frames); default 767 as the paper")
    gen.add_argument("--crops-per-scene", type=int, default=5, help="256×256 RoI crops per scene (default 5)")
    gen.add_argument("--split-ratios", type=float, nargs=3, default=[6.0, 2.0, 2.0], metavar=("TRAIN", "VAL", "TEST"))
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--mm-per-px", type=float, nargs=2, default=[0.6, 1.0], metavar=("MIN", "MAX"))
    gen.add_argument("--backgrounds", nargs="+", default=list(BACKGROUNDS), choices=BACKGROUNDS)
    gen.add_argument("--cache-dir", type=Path, default=None, help="default: $BENCHBENCH_CACHE, else ~/.cache/benchbench")
    gen.add_argument("--workers", type=int, default=0, help="processes (0: one per core)")
    gen.add_argument("--kind", default="crop", choices=["crop", "full"],
                     help="crop: the 256×256 RoI crops (default); full: the scenes' full frames, a folder of their own")
    gen.add_argument("--split", action="append", choices=list(SPLITS),
                     help="a split to generate (repeatable; default: all three)")
    gen.set_defaults(func=_generate)

    sheet = commands.add_parser(
        "sheet", help="write a PNG contact sheet of samples with P_w (red), P_r1 (green), P_r2 (blue) drawn",
        description="Contact sheet of RoI crops and full frames (RoI box in yellow) of the synthetic stills, "
                    "or of a LabelMe folder given with --root.",
    )
    sheet.add_argument("--root", type=Path, default=None, help="a LabelMe folder instead of the synthetic stills")
    sheet.add_argument("--split", default="train")
    sheet.add_argument("--n-scenes", type=int, default=40, help="synthetic scenes to generate for the sheet")
    sheet.add_argument("--seed", type=int, default=0)
    sheet.add_argument("--crops", type=int, default=32)
    sheet.add_argument("--frames", type=int, default=4, help="full frames below the crops")
    sheet.add_argument("--columns", type=int, default=8)
    sheet.add_argument("--crop-scale", type=float, default=1.0, help="size of the crops on the sheet (1: 256 px)")
    sheet.add_argument("--frame-scale", type=float, default=0.25, help="size of the full frames (0.25: 480×270)")
    sheet.add_argument("--cache-dir", type=Path, default=None)
    sheet.add_argument("--out", type=Path, default=None, help="default: <cache>/pictures/contact_sheet.png")
    sheet.set_defaults(func=_sheet)

    clip = commands.add_parser(
        "clip", help="write a short mp4 of a synthetic sequence with its ground-truth points",
        description="Render (or reuse) the first frames of one synthetic sequence and write them with points drawn.",
    )
    clip.add_argument("--sequence", default="Italy2_highspeed", choices=list(SEQUENCES))
    clip.add_argument("--frames", type=int, default=90)
    clip.add_argument("--kind", default="crop", choices=["crop", "full"])
    clip.add_argument("--cache-dir", type=Path, default=None)
    clip.add_argument("--out", type=Path, default=None, help="default: <cache>/pictures/<sequence>_<kind>.mp4")
    clip.set_defaults(func=_clip)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
