<!--
  2-DOF vibro-impact oscillator (seed paper, first half).

  Units: SI throughout (m, kg, s, N, N/m, N*s/m).
  qpos = (x1, x2) and qvel = (x1', x2'), the paper's coordinates: both masses are
  world slider joints along x, so their displacements are measured from the
  unstretched springs.

    m1 x1'' + c1 x1 + c2 (x1 - x2) + b1 x1' + b2 (x1' - x2') = a1 sin(wt)
    m2 x2'' + c3 (x2 - B) - c2 (x1 - x2) - b2 (x1' - x2') = a2 sin(wt)
    c3 = 0 for x2 <= B, c3 = 1000 c1 for x2 > B

  The obstacle is a real geom contact (sphere impactor on m2 against a plane wall
  at x2 = B). solref is in the direct format (-stiffness, -damping), stiffness =
  c3 / m2 = 1000 * 24213 / 50 = 484260 s^-2, and solimp pins the impedance at
  mjMINIMP on both geoms, so the contact force is c3 (x2 - B) (DESIGN.md section 3).
  The forcing is applied by two motor actuators whose gears are a1 and a2 (N);
  the driver sets ctrl = sin(wt).

  Every parameter can be overridden through MjSpec (vibro.models), without
  editing this file.
-->
<mujoco model="vibro_impact">
  <compiler angle="radian"/>

  <!-- dt = 1e-4 s; the driver replaces it with T/N per excitation frequency. -->
  <option timestep="1e-4" integrator="Euler" gravity="0 0 0">
    <!-- exact constraint-space inverse inertia (1/m2) rather than the estimate -->
    <flag diagexact="enable"/>
  </option>

  <default>
    <default class="mass">
      <joint type="slide" axis="1 0 0" limited="false" armature="0" frictionloss="0"/>
      <geom type="box" size="0.1 0.1 0.1" contype="0" conaffinity="0" density="0"/>
    </default>
    <default class="obstacle">
      <!-- normal-only contact: c3 = 1000 c1 = 24213000 N/m, stiffness/m2 = 484260 -->
      <geom contype="1" conaffinity="1" condim="1" margin="0" gap="0"
            solref="-484260 0" solimp="0.0001 0.0001 0.001 0.5 2" rgba="0.6 0.6 0.6 1"/>
    </default>
  </default>

  <worldbody>
    <!-- m1 = 100 kg, spring c1 = 24213 N/m and damper b1 = 4000 N*s/m to ground -->
    <body name="m1" pos="0 0 0.3">
      <inertial pos="0 0 0" mass="100" diaginertia="1 1 1"/>
      <joint name="x1" class="mass" stiffness="24213" springref="0" damping="4000"/>
      <geom name="m1" class="mass" rgba="0.2 0.4 0.8 1"/>
    </body>

    <!-- m2 = 50 kg, drawn 0.5 m to the right of m1; its impactor touches the wall
         when x2 = B -->
    <body name="m2" pos="0.5 0 0.3">
      <inertial pos="0 0 0" mass="50" diaginertia="1 1 1"/>
      <joint name="x2" class="mass" stiffness="0" damping="0"/>
      <geom name="m2" class="mass" size="0.07 0.07 0.07" rgba="0.85 0.35 0.2 1"/>
      <geom name="impactor" class="obstacle" type="sphere" size="0.02" pos="0.09 0 0"/>
    </body>

    <!-- wall at x2 = B = 0.03 m: 0.5 (m2 origin) + 0.09 + 0.02 (impactor) + B -->
    <body name="wall" pos="0.64 0 0.3">
      <geom name="wall" class="obstacle" type="plane" size="0.3 0.3 0.01" zaxis="-1 0 0"/>
    </body>
  </worldbody>

  <tendon>
    <!-- coupling x2 - x1: spring c2 = 3969 N/m, damper b2 = 0 -->
    <fixed name="coupling" stiffness="3969" springlength="0" damping="0">
      <joint joint="x1" coef="-1"/>
      <joint joint="x2" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- F1 = a1 sin(wt), F2 = a2 sin(wt): ctrl is sin(wt), gear the amplitude (N) -->
    <motor name="F1" joint="x1" gear="0" ctrllimited="false"/>
    <motor name="F2" joint="x2" gear="100" ctrllimited="false"/>
  </actuator>
</mujoco>
