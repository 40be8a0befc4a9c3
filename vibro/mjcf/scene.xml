<!-- Viewing scene for the vibro-impact oscillator: floor, light, camera. -->
<mujoco model="vibro_impact_scene">
  <include file="vibro_impact.xml"/>

  <visual>
    <global azimuth="90" elevation="-15"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="4 4" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0.3 0 2" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.05" material="grid" contype="0" conaffinity="0"/>
    <camera name="side" pos="0.3 -1.6 0.5" xyaxes="1 0 0 0 0.3 1"/>
  </worldbody>
</mujoco>
