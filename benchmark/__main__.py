"""``python -m benchmark`` is the same as the ``slewbench`` command."""

import sys

from .cli import main

sys.exit(main())
