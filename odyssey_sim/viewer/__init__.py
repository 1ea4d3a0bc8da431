"""MuJoCo's interactive viewer on our plant (live closed loop with the hydrodynamics) and the
scene decorations (thrust arrows, set-point) that the viewer and the offscreen strips share.

:mod:`~odyssey_sim.viewer.live` (the passive-viewer loop), :mod:`~odyssey_sim.viewer.scene`
(decorations), :mod:`~odyssey_sim.viewer.perturbation` (mouse pushes through the added mass).
Importing this package opens no window and needs no display.
"""
