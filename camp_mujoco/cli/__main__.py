"""``python -m camp_mujoco.cli``: the ``camp`` command."""

import sys

from camp_mujoco.cli import main

sys.exit(main())
