"""The ``odyssey-sim`` command line: every argparse line of the project lives in this package."""

from odyssey_sim.cli.app import main

__all__ = ["main"]
