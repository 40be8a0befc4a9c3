<!--
  Quarter car with an asymmetric damper (seed paper, second half).

  Units: SI throughout (m, kg, s, N, N/m, N*s/m).
  qpos = (z1, z2) and qvel = (z1', z2'): the unsprung mass m1 and the sprung mass
  m2 are world slider joints along z, measured from static equilibrium.

    m1 z1'' + c1 (z1 - z0) + c2 (z1 - z2) + b (z1' - z2') = 0
    m2 z2'' + c2 (z2 - z1) + b (z2' - z1') = 0
    z0 = a sin(wt),  b = 2300 in rebound ((z2 - z1)' > 0), 1351 in compression

  Gravity is off: the equations are written about static equilibrium, where the
  springs already carry the weights, so gravity would only shift the origin (and
  a bump-stop clearance is measured from that equilibrium too).

  The tyre is undamped, so the road enters as the force c1 z0 = c1 a sin(wt) on m1:
  a motor actuator on z1 with gear c1 a (N); the driver sets its ctrl = sin(wt).
  The asymmetric damper lives in the engine: two velocity actuators on the
  suspension tendon z2 - z1, with ctrl 0, each force-limited to one sign, so that
  one acts only in rebound and the other only in compression (DESIGN.md section 3).

  The bump stop (bumper sphere on m2 over a pad on m1) is off in the paper's
  case; vibro enables it and places it at the clearance when bump_stiffness > 0.
  Every parameter can be overridden through MjSpec (vibro.systems.quarter_car).
-->
<mujoco model="quarter_car">
  <compiler angle="radian"/>

  <!-- dt = 1e-4 s; the driver replaces it with T/N per excitation frequency. Euler:
       implicitfast would treat the velocity actuators' damping implicitly. -->
  <option timestep="1e-4" integrator="Euler" gravity="0 0 0">
    <!-- exact constraint-space inverse inertia (1/m1 + 1/m2) for the bump stop -->
    <flag diagexact="enable"/>
  </option>

  <default>
    <default class="mass">
      <joint type="slide" axis="0 0 1" limited="false" armature="0" frictionloss="0"/>
      <geom type="box" contype="0" conaffinity="0" density="0"/>
    </default>
    <default class="damper">
      <!-- force = -kv (z2 - z1)' with ctrl = 0, clamped to one sign -->
      <velocity ctrllimited="false" forcelimited="true"/>
    </default>
    <default class="bumpstop">
      <!-- normal-only contact, disabled until vibro writes a bump stiffness into solref
           (direct format: -k (1/m1 + 1/m2), here k = 100 c2, impedance at mjMINIMP) -->
      <geom contype="0" conaffinity="0" condim="1" margin="0" gap="0"
            solref="-94769 0" solimp="0.0001 0.0001 0.001 0.5 2" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>

  <worldbody>
    <!-- m1 = 28 kg on the tyre spring c1 = 170000 N/m to the road (force form) -->
    <body name="m1" pos="0 0 0.3">
      <inertial pos="0 0 0" mass="28" diaginertia="1 1 1"/>
      <joint name="z1" class="mass" stiffness="170000" springref="0" damping="0"/>
      <geom name="wheel" class="mass" size="0.12 0.08 0.12" rgba="0.15 0.15 0.15 1"/>
      <!-- pad top at 0.3 + 0.13 + 0.01 = 0.44 m -->
      <geom name="pad" class="bumpstop" type="box" size="0.04 0.04 0.01" pos="0 0 0.13"/>
    </body>

    <!-- m2 = 280 kg, 0.5 m above m1; the bumper bottom is at 0.8 - 0.32 - 0.02 = 0.46 m,
         so the bump stop engages at z1 - z2 = 0.02 m (moved to the clearance by vibro) -->
    <body name="m2" pos="0 0 0.8">
      <inertial pos="0 0 0" mass="280" diaginertia="1 1 1"/>
      <joint name="z2" class="mass" stiffness="0" damping="0"/>
      <geom name="body" class="mass" size="0.25 0.25 0.08" rgba="0.2 0.4 0.8 1"/>
      <geom name="bumper" class="bumpstop" type="sphere" size="0.02" pos="0 0 -0.32"/>
    </body>
  </worldbody>

  <tendon>
    <!-- suspension travel z2 - z1 (> 0 extension): spring c2 = 24123.21 N/m; the damper
         is the two actuators below, so no tendon damping -->
    <fixed name="suspension" stiffness="24123.21" springlength="0" damping="0">
      <joint joint="z1" coef="-1"/>
      <joint joint="z2" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- road force c1 z0 = c1 a sin(wt): ctrl is sin(wt), gear c1 a = 170000 * 0.01 N -->
    <motor name="road" joint="z1" gear="1700" ctrllimited="false"/>
    <!-- rebound, (z2 - z1)' > 0: kv = 2300 N*s/m, force <= 0 (1e9 N: no practical bound) -->
    <velocity name="damper_rebound" class="damper" tendon="suspension" kv="2300" forcerange="-1e9 0"/>
    <!-- compression, (z2 - z1)' < 0: kv = 1351 N*s/m, force >= 0 -->
    <velocity name="damper_compression" class="damper" tendon="suspension" kv="1351" forcerange="0 1e9"/>
  </actuator>
</mujoco>
