"""The MJCF models (vehicles generated from their descriptions, plus the scene and the Fig. 3
oscillator), shipped as the data package ``odyssey_sim.mjcf`` (``pyproject.toml`` maps this
folder into the package; :func:`odyssey_sim.resources.mjcf_path` finds the files)."""
