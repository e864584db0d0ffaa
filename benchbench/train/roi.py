"""python -m benchbench.train.roi [KEY=VALUE ...]: train the RoI network, as python -m benchbench.train roi=yolov3_tiny."""

import shlex
import sys

from benchbench.train.cli import ROI, run_command

if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(run_command(ROI, args, "python -m benchbench.train.roi " + " ".join(shlex.quote(a) for a in args)))
