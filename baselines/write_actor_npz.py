"""``python -m baselines.write_actor_npz FOLDER [FOLDER ...]``: (re)write the torch-free ``actor.npz`` of folders.

Needs the ``train`` extra (the SB3 model is read to extract the weights); see :mod:`baselines.numpy_policy`.
A module of its own because ``import baselines`` already imports :mod:`baselines.numpy_policy`, which
``python -m`` would then run a second time.
"""

import sys

from .numpy_policy import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
