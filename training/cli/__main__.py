"""``python -m training.cli ...``: the ``pkm`` console script without installing it."""

import sys

from .main import main

sys.exit(main())
