"""Files that ship with the package: the MJCF models and the golden baselines.

Every path the code reads is found here, inside the installed package (``importlib.resources``),
never through the repository's folders, so a plain ``pip install .`` works from any folder.
``odyssey_sim/mjcf`` is a symlink to the repository's top-level ``mjcf/`` folder; setuptools
copies its files into the wheel as package data (``pyproject.toml``,
``[tool.setuptools.package-data]``), so an installed package holds the real files.
``.ci/run`` checks this with a non-editable wheel run from an unrelated folder.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def mjcf_path(name: str) -> Path:
    """Path of the shipped MJCF file ``name`` (e.g. ``"oscillator.xml"``)."""
    return Path(str(resources.files("odyssey_sim") / "mjcf" / name))


def baseline_dir() -> Path:
    """Folder of the golden-baseline JSON files used by ``odyssey-sim check``."""
    return Path(str(resources.files("odyssey_sim.studies") / "baselines"))
