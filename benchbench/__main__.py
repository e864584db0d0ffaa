"""python -m benchbench: run the benchmark (the same as python -m benchbench.run)."""

import sys

from benchbench.run.__main__ import main

sys.exit(main())
