"""Files that ship with the package: the MJCF models and the golden baselines.

Every path the code reads is found here, inside the installed package (``importlib.resources``),
never through the repository's folders, so a plain ``pip install .`` works from any folder.
The repository's top-level ``mjcf/`` folder is the package ``odyssey_sim.mjcf`` (``pyproject.toml``
maps it with ``package-dir``, no symlink), and its XML files ship as package data, so an
installed package holds the real files.
``.ci/run`` checks this with a non-editable wheel run from an unrelated folder.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def mjcf_path(name: str) -> Path:
    """Path of the shipped MJCF file ``name`` (e.g. ``"oscillator.xml"``)."""
    return Path(str(resources.files("odyssey_sim.mjcf") / name))


def baseline_dir() -> Path:
    """Folder of the golden-baseline JSON files used by ``odyssey-sim check``."""
    return Path(str(resources.files("odyssey_sim.studies") / "baselines"))
