<!-- Viewing scene for the quarter car: floor (the mean road), light, camera. -->
<mujoco model="quarter_car_scene">
  <include file="quarter_car.xml"/>

  <visual>
    <global azimuth="90" elevation="-10"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="4 4" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 3" dir="0 0 -1"/>
    <!-- the wheel's bottom is at 0.18 m at rest -->
    <geom name="floor" type="plane" pos="0 0 0.18" size="2 2 0.05" material="grid"
          contype="0" conaffinity="0"/>
    <camera name="side" pos="0 -2.5 0.6" xyaxes="1 0 0 0 0.1 1"/>
  </worldbody>
</mujoco>
