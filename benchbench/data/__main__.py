"""`python -m benchbench.data`: generate the synthetic data, draw a contact sheet, write a clip."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchbench.data.synthetic.params import BACKGROUNDS
from benchbench.data.synthetic.stills import StillsSpec, generate_stills


def _generate(args: argparse.Namespace) -> int:
    """Generate (or find in the cache) the synthetic stills and print their folder."""
    spec = StillsSpec(
        n_scenes=args.n_scenes, crops_per_scene=args.crops_per_scene, split_ratios=list(args.split_ratios),
        seed=args.seed, mm_per_px_min=args.mm_per_px[0], mm_per_px_max=args.mm_per_px[1],
        backgrounds=list(args.backgrounds),
    )
    folder = generate_stills(spec, args.cache_dir, args.workers)
    print(folder)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The command line of `python -m benchbench.data`."""
    parser = argparse.ArgumentParser(prog="python -m benchbench.data", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    gen = commands.add_parser(
        "generate", help="render the synthetic stills (full frames + RoI crops, LabelMe layout) into the cache",
        description="Render the synthetic stills into <cache>/synthetic/stills-<hash>/ (reused if present).",
    )
    gen.add_argument("--n-scenes", type=int, default=767, help="scenes (full frames); default 767 as the paper")
    gen.add_argument("--crops-per-scene", type=int, default=5, help="256×256 RoI crops per scene (default 5)")
    gen.add_argument("--split-ratios", type=float, nargs=3, default=[6.0, 2.0, 2.0], metavar=("TRAIN", "VAL", "TEST"))
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--mm-per-px", type=float, nargs=2, default=[0.6, 1.0], metavar=("MIN", "MAX"))
    gen.add_argument("--backgrounds", nargs="+", default=list(BACKGROUNDS), choices=BACKGROUNDS)
    gen.add_argument("--cache-dir", type=Path, default=None, help="default: $BENCHBENCH_CACHE, else <repo>/cache")
    gen.add_argument("--workers", type=int, default=0, help="processes (0: one per core)")
    gen.set_defaults(func=_generate)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
