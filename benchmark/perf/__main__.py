"""``python -m benchmark.perf`` is the same as ``slewbench bench``."""

import sys

from . import main

sys.exit(main())
