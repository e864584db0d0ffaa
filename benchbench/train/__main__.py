"""python -m benchbench.train: train a detector (or, with roi=... or refiner=..., the RoI network or a refiner)."""

import sys

from benchbench.train.cli import main

sys.exit(main())
