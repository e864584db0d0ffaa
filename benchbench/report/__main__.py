"""python -m benchbench.report FOLDER ...: tables and figures from run records."""

import sys

from benchbench.report.cli import main

sys.exit(main())
