<!--
  Figure 3 plant of Hover's paper: an undamped unit oscillator, natural frequency 1 rad/s.
  Unit mass on a slide joint along world x with a unit spring (stiffness 1 N/m, springref 0,
  no damping, no armature, no friction), driven by a force actuator u (N):
      x'' = -x + u        (x in m, u in N)
  No gravity and no contacts matter (the slide is along x and collisions are disabled).
  RK4 at 1 ms: the ZOH control is constant within each step (MuJoCo holds ctrl over the RK4
  stages), so the sample-instant states match the exact discrete model to ~1e-12; see
  tests/test_oscillator_study.py (semi-implicit Euler at this step is off by ~1e-3).
-->
<mujoco model="oscillator">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 0">
    <flag contact="disable"/>
  </option>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="rail" type="box" size="2 0.02 0.02" pos="0 0 -0.12" rgba="0.5 0.5 0.5 1"
          contype="0" conaffinity="0" mass="0"/>
    <body name="mass" pos="0 0 0">
      <joint name="slide" type="slide" axis="1 0 0" stiffness="1" springref="0" damping="0"
             armature="0" frictionloss="0"/>
      <geom name="block" type="box" size="0.1 0.1 0.1" mass="1" rgba="0.2 0.4 0.8 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="force" joint="slide" gear="1" ctrllimited="false"/>
  </actuator>

  <sensor>
    <jointpos name="x" joint="slide"/>
    <jointvel name="xdot" joint="slide"/>
  </sensor>
</mujoco>
