<!--
  FrictionArm: a 6-DoF humanoid-like right arm for Garofalo & Ott, "Limit cycle control
  using energy function regulation with friction compensation" (Paper F).

  TORO-inspired, not TORO: the paper's robot is not public. The arm has TORO's joint
  layout (shoulder 3, elbow 1, wrist 2) with plausible link lengths and masses for a
  1.7 m humanoid; the torso is fixed (TORO balances on its legs in the experiment).

  World frame: x forward, y to the robot's left, z up; the right shoulder is at
  (0, -0.2, 1.3) m. At q = 0 the arm hangs straight down.
    q1 shoulder pitch (flexion, axis y)    q4 elbow (flexion, axis y)
    q2 shoulder roll (abduction, axis x)   q5 wrist rotation (axis z)
    q3 shoulder yaw (rotation, axis z)     q6 wrist pitch (axis y)
  Link masses [kg]: 1.2, 1.0, 2.0 (upper arm, 0.30 m), 1.5 (forearm, 0.28 m), 0.5, 0.5.

  Joint friction, tau_f = -f_v qdot - f_c sgn(qdot) (Paper F (26) with pi <= 0): viscous as
  joint damping, Coulomb as MuJoCo's frictionloss (dry friction with stiction). The values
  here are the defaults of FrictionArm-v0 (see lc_envs/friction_arm.py for how they were
  chosen); the environment's keywords override them.

  The arm is the first body under worldbody because Pinocchio's MJCF parser reads only
  that one. Units: m, kg, s, rad.
-->
<mujoco model="friction_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable" energy="enable"/>
  </option>

  <visual>
    <global offwidth="640" offheight="480"/>
    <!-- software (EGL/OSMesa) rendering: small shadow maps, no multisampling -->
    <quality shadowsize="1024" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>

  <default>
    <joint type="hinge" damping="0.25" frictionloss="0.25" armature="0"/>
    <geom contype="0" conaffinity="0" density="0" rgba="0.7 0.7 0.75 1"/>
    <default class="limb">
      <geom type="capsule" size="0.035" rgba="0.35 0.5 0.7 1"/>
    </default>
  </default>

  <worldbody>
    <body name="shoulder_pitch_link" pos="0 -0.2 1.3">
      <joint name="q1" axis="0 1 0"/>
      <inertial pos="0 -0.03 0" mass="1.2" diaginertia="0.0025 0.002 0.0025"/>
      <geom type="cylinder" size="0.05 0.04" euler="1.5707963267948966 0 0" pos="0 -0.03 0"/>
      <body name="shoulder_roll_link" pos="0 -0.06 0">
        <joint name="q2" axis="1 0 0"/>
        <inertial pos="0 0 -0.03" mass="1.0" diaginertia="0.002 0.002 0.0015"/>
        <geom type="cylinder" size="0.045 0.035" euler="0 1.5707963267948966 0"/>
        <body name="upper_arm" pos="0 0 -0.05">
          <joint name="q3" axis="0 0 1"/>
          <inertial pos="0 0 -0.13" mass="2.0" diaginertia="0.015 0.015 0.002"/>
          <geom class="limb" fromto="0 0 0 0 0 -0.25"/>
          <body name="forearm" pos="0 0 -0.25">
            <joint name="q4" axis="0 1 0"/>
            <inertial pos="0 0 -0.13" mass="1.5" diaginertia="0.0098 0.0098 0.0015"/>
            <geom class="limb" size="0.03" fromto="0 0 0 0 0 -0.28"/>
            <body name="wrist" pos="0 0 -0.28">
              <joint name="q5" axis="0 0 1"/>
              <inertial pos="0 0 -0.02" mass="0.5" diaginertia="0.0004 0.0004 0.0003"/>
              <geom type="cylinder" size="0.03 0.02" pos="0 0 -0.02"/>
              <body name="hand" pos="0 0 -0.04">
                <joint name="q6" axis="0 1 0"/>
                <inertial pos="0 0 -0.07" mass="0.5" diaginertia="0.0009 0.0008 0.0003"/>
                <geom type="box" size="0.015 0.045 0.07" pos="0 0 -0.07" rgba="0.85 0.7 0.6 1"/>
                <site name="palm" pos="0 0 -0.1"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <light name="key" pos="1.5 -1.5 2.5" dir="-1 1 -1" diffuse="0.8 0.8 0.8"/>
    <camera name="side" pos="0.1 -2.4 1.0" xyaxes="1 0 0 0 0 1"/>
    <camera name="track" mode="targetbody" target="forearm" pos="1.3 -1.7 1.5"/>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.92 0.92 0.92 1"/>
    <geom name="torso" type="box" pos="0 0 1.05" size="0.1 0.15 0.3" rgba="0.8 0.8 0.82 1"/>
    <geom name="head" type="sphere" pos="0 0 1.5" size="0.1" rgba="0.8 0.8 0.82 1"/>
    <geom name="pelvis" type="box" pos="0 0 0.7" size="0.09 0.13 0.06" rgba="0.8 0.8 0.82 1"/>
    <geom name="left_leg" type="capsule" fromto="0 0.09 0.65 0 0.09 0.05" size="0.05" rgba="0.8 0.8 0.82 1"/>
    <geom name="right_leg" type="capsule" fromto="0 -0.09 0.65 0 -0.09 0.05" size="0.05" rgba="0.8 0.8 0.82 1"/>
  </worldbody>

  <actuator>
    <motor name="tau1" joint="q1" ctrlrange="-100 100"/>
    <motor name="tau2" joint="q2" ctrlrange="-100 100"/>
    <motor name="tau3" joint="q3" ctrlrange="-100 100"/>
    <motor name="tau4" joint="q4" ctrlrange="-100 100"/>
    <motor name="tau5" joint="q5" ctrlrange="-100 100"/>
    <motor name="tau6" joint="q6" ctrlrange="-100 100"/>
  </actuator>
</mujoco>
