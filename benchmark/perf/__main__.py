"""``python -m benchmark.perf`` is the same as ``slewbench bench``."""

import sys

from .command import main

sys.exit(main())
