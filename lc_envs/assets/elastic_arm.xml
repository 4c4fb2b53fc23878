<!--
  ElasticArm: the 3-link elastic-joint arm of Garofalo & Ott, "Energy based limit cycle
  control of elastically actuated robots" (Paper E), Table I.

  Planar arm in the vertical x-z plane, base on the floor (z = 0), hinge axes along +y.
  Joint angles are measured from the upward vertical: q = 0 is the arm standing straight up,
  a positive angle tilts a link from +z towards +x.

  Per module (Table I): link length 0.4 m, mass 5 kg, inertia 0.2 kg m^2 about the centre of
  mass (which the paper leaves open and which sits at mid-link here), spring stiffness
  200 N m/rad, motor inertia 0.6325 kg m^2.

  Model E(3) neglects the inertial coupling between motors and links (high gear ratio).
  MuJoCo reproduces it exactly with rotor bodies that hang from the world frame, one hinge
  each, coupled to their link joint only through a fixed tendon theta_i - q_i with
  stiffness K and rest length 0: the tendon spring applies K (theta - q) to the link joint
  and -K (theta - q) to the rotor joint. The rotors are drawn as discs beside the base.

  The arm is the first body under worldbody because Pinocchio's MJCF parser reads only
  that one: the controller's model is the link side, E(3a).

  Units: m, kg, s, rad.
-->
<mujoco model="elastic_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable" energy="enable"/>
  </option>

  <visual>
    <global offwidth="640" offheight="480"/>
    <!-- software (EGL/OSMesa) rendering: small shadow maps, no multisampling -->
    <quality shadowsize="1024" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>

  <default>
    <joint type="hinge" axis="0 1 0" damping="0" armature="0" frictionloss="0"/>
    <geom contype="0" conaffinity="0" density="0"/>
    <default class="link">
      <geom type="capsule" size="0.025" rgba="0.25 0.45 0.75 1"/>
    </default>
    <default class="rotor">
      <geom type="cylinder" size="0.05 0.02" euler="1.5707963267948966 0 0" rgba="0.8 0.5 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.5 -2 2.5" dir="-0.2 1 -1" diffuse="0.8 0.8 0.8"/>
    <camera name="side" pos="0 -2.6 0.6" xyaxes="1 0 0 0 0 1"/>
    <camera name="track" mode="targetbody" target="link3" pos="1.5 -2.2 1.3"/>

    <body name="link1" pos="0 0 0">
      <joint name="q1"/>
      <inertial pos="0 0 0.2" mass="5" diaginertia="0.2 0.2 0.2"/>
      <geom class="link" fromto="0 0 0 0 0 0.4"/>
      <body name="link2" pos="0 0 0.4">
        <joint name="q2"/>
        <inertial pos="0 0 0.2" mass="5" diaginertia="0.2 0.2 0.2"/>
        <geom class="link" fromto="0 0 0 0 0 0.4"/>
        <body name="link3" pos="0 0 0.4">
          <joint name="q3"/>
          <inertial pos="0 0 0.2" mass="5" diaginertia="0.2 0.2 0.2"/>
          <geom class="link" fromto="0 0 0 0 0 0.4"/>
          <geom name="ee_plate" type="box" pos="0 0 0.4" size="0.08 0.04 0.008" rgba="0.2 0.2 0.2 1"/>
          <site name="ee" pos="0 0 0.4"/>
        </body>
      </body>
    </body>

    <geom name="floor" type="plane" size="1.5 1.5 0.05" rgba="0.92 0.92 0.92 1"/>
    <geom name="target_height" type="box" pos="0 0.3 0.8" size="1.2 0.002 0.002" rgba="0.2 0.7 0.3 0.6"/>

    <body name="rotor1" pos="-0.6 0.2 0.1">
      <joint name="theta1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.6325 0.6325 0.6325"/>
      <geom class="rotor"/>
      <geom type="box" pos="0 0 0.035" size="0.004 0.021 0.015" rgba="0.1 0.1 0.1 1"/>
    </body>
    <body name="rotor2" pos="-0.45 0.2 0.1">
      <joint name="theta2"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.6325 0.6325 0.6325"/>
      <geom class="rotor"/>
      <geom type="box" pos="0 0 0.035" size="0.004 0.021 0.015" rgba="0.1 0.1 0.1 1"/>
    </body>
    <body name="rotor3" pos="-0.3 0.2 0.1">
      <joint name="theta3"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.6325 0.6325 0.6325"/>
      <geom class="rotor"/>
      <geom type="box" pos="0 0 0.035" size="0.004 0.021 0.015" rgba="0.1 0.1 0.1 1"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="spring1" stiffness="200" springlength="0">
      <joint joint="theta1" coef="1"/>
      <joint joint="q1" coef="-1"/>
    </fixed>
    <fixed name="spring2" stiffness="200" springlength="0">
      <joint joint="theta2" coef="1"/>
      <joint joint="q2" coef="-1"/>
    </fixed>
    <fixed name="spring3" stiffness="200" springlength="0">
      <joint joint="theta3" coef="1"/>
      <joint joint="q3" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <motor name="tau_m1" joint="theta1" ctrlrange="-1000 1000"/>
    <motor name="tau_m2" joint="theta2" ctrlrange="-1000 1000"/>
    <motor name="tau_m3" joint="theta3" ctrlrange="-1000 1000"/>
  </actuator>
</mujoco>
