"""``python -m odyssey_sim.cli`` is ``odyssey-sim``."""

import sys

from odyssey_sim.cli import entry

sys.exit(entry())
