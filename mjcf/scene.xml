<!-- Odyssey IV in open water, for MuJoCo's own viewer:
       python -m mujoco.viewer --mjcf mjcf/scene.xml
     The viewer runs MuJoCo alone: without odyssey_sim's hydrodynamics the vehicle is in vacuum
     (no buoyancy, added mass or drag), so it sinks under gravity. -->
<mujoco model="odyssey4 scene">
  <include file="odyssey4.xml"/>

  <statistic center="0 0 0" extent="2.5"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.05 0.2 0.35 1"/>
    <global azimuth="120" elevation="-20"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.1 0.35 0.55" rgb2="0 0.05 0.12"
             width="512" height="3072"/>
    <texture type="2d" name="seabed" builtin="checker" mark="edge" rgb1="0.45 0.4 0.3"
             rgb2="0.4 0.35 0.25" markrgb="0.6 0.6 0.6" width="300" height="300"/>
    <material name="seabed" texture="seabed" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>

  <worldbody>
    <light pos="0 0 5" dir="0 0 -1" directional="true"/>
    <!-- visual seabed 20 m below the hover point; no contact -->
    <geom name="seabed" size="0 0 0.05" pos="0 0 -20" type="plane" material="seabed"
          contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
