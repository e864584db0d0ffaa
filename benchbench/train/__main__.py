"""python -m benchbench.train: train a detector (or, with roi=..., the RoI network)."""

import sys

from benchbench.train.trainer import main

sys.exit(main())
