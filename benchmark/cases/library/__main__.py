"""``python -m benchmark.cases.library generate|check [--dir DIR]``."""

import sys

from .command import main

sys.exit(main())
