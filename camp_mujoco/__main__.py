"""``python -m camp_mujoco`` is the ``camp`` command."""

import sys

from camp_mujoco.cli import main

sys.exit(main())
