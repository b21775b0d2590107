<!--
  Go1-class quadruped, written for colf-mb (physics/legged.py). SI units: m, kg, kg m^2, rad, N m.
  Simplified: primitive collision shapes, principal inertias taken on the body axes (the small
  products of inertia of the source model are dropped), left/right symmetric centres of mass.

  Sources of the numbers:
  [S1] Unitree Go1 published specifications (unitree.com/go1): about 12 kg with battery,
       0.645 x 0.28 x 0.40 m standing; knee joint torque 35.55 N m, hip/thigh 23.7 N m
       (also unitree_ros go1_description/xacro/const.xacro: hip/thigh effort 23.7, calf 35.55).
  [S2] google-deepmind/mujoco_menagerie, unitree_go1/go1.xml (BSD-3, derived from Unitree's public
       go1_description URDF), consulted for published numbers only:
       trunk mass 5.204 kg, principal inertia (0.0717, 0.0630, 0.0168) kg m^2 with its long axis
       along x, COM (0.0223, 0.002, -0.0005) m; hip 0.68 kg at (+-0.1881, +-0.04675, 0) m from the
       trunk; thigh 1.009 kg, 0.08 m outboard of the hip; calf 0.196 kg, 0.213 m below the knee;
       foot sphere radius 0.023 m, 0.213 m below the knee (thigh and calf 0.213 m);
       joint ranges abduction +-0.863, hip -0.686..4.501, knee -2.818..-0.888 rad;
       rotor armature 0.01 kg m^2; foot friction 0.8; standing pose (0, 0.9, -1.8) rad.
  Total mass: 5.204 + 4 (0.68 + 1.009 + 0.196) = 12.74 kg.
  Joint order (per leg FR, FL, RR, RL): abduction (x axis), hip (y axis), knee (y axis).
  Torque limits are in the actuatorfrcrange of each joint (the controller clamps to them).
-->
<mujoco model="go1_class">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="trunk" pos="0 0 0.29">
      <freejoint name="root"/>
      <inertial pos="0.0223 0 0" mass="5.204" diaginertia="0.0168 0.0630 0.0717"/>
      <geom name="trunk" type="box" size="0.19 0.07 0.055" friction="0.5"/>
      <!-- head: [S2] has a collision box at x = 0.25 m in front of the trunk; it is the front the robot pushes with -->
      <geom name="head" type="box" pos="0.25 0 0" size="0.025 0.06 0.045" friction="0.5"/>

      <body name="FR_hip" pos="0.1881 -0.04675 0">
        <inertial pos="-0.0049 0.0076 0" mass="0.68" diaginertia="0.000399 0.000733 0.000468"/>
        <joint name="FR_hip_joint" type="hinge" axis="1 0 0" range="-0.863 0.863" armature="0.01" damping="0.1" actuatorfrcrange="-23.7 23.7"/>
        <geom name="FR_hip" type="sphere" size="0.045" friction="0.5"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.003 0.0193 -0.0305" mass="1.009" diaginertia="0.0046 0.00469 0.00082"/>
          <joint name="FR_thigh_joint" type="hinge" axis="0 1 0" range="-0.686 4.501" armature="0.01" damping="0.1" actuatorfrcrange="-23.7 23.7"/>
          <geom name="FR_thigh" type="capsule" size="0.02" fromto="0 0 -0.03 0 0 -0.19" friction="0.5"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.0043 0 -0.146" mass="0.196" diaginertia="0.00148 0.0015 0.000036"/>
            <joint name="FR_calf_joint" type="hinge" axis="0 1 0" range="-2.818 -0.888" armature="0.01" damping="0.1" actuatorfrcrange="-35.55 35.55"/>
            <geom name="FR_calf" type="capsule" size="0.013" fromto="0 0 -0.02 0 0 -0.18" friction="0.5"/>
            <geom name="FR_foot" type="sphere" size="0.023" pos="0 0 -0.213" friction="0.8"/>
          </body>
        </body>
      </body>

      <body name="FL_hip" pos="0.1881 0.04675 0">
        <inertial pos="-0.0049 -0.0076 0" mass="0.68" diaginertia="0.000399 0.000733 0.000468"/>
        <joint name="FL_hip_joint" type="hinge" axis="1 0 0" range="-0.863 0.863" armature="0.01" damping="0.1" actuatorfrcrange="-23.7 23.7"/>
        <geom name="FL_hip" type="sphere" size="0.045" friction="0.5"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <inertial pos="-0.003 -0.0193 -0.0305" mass="1.009" diaginertia="0.0046 0.00469 0.00082"/>
          <joint name="FL_thigh_joint" type="hinge" axis="0 1 0" range="-0.686 4.501" armature="0.01" damping="0.1" actuatorfrcrange="-23.7 23.7"/>
          <geom name="FL_thigh" type="capsule" size="0.02" fromto="0 0 -0.03 0 0 -0.19" friction="0.5"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.0043 0 -0.146" mass="0.196" diaginertia="0.00148 0.0015 0.000036"/>
            <joint name="FL_calf_joint" type="hinge" axis="0 1 0" range="-2.818 -0.888" armature="0.01" damping="0.1" actuatorfrcrange="-35.55 35.55"/>
            <geom name="FL_calf" type="capsule" size="0.013" fromto="0 0 -0.02 0 0 -0.18" friction="0.5"/>
            <geom name="FL_foot" type="sphere" size="0.023" pos="0 0 -0.213" friction="0.8"/>
          </body>
        </body>
      </body>

      <body name="RR_hip" pos="-0.1881 -0.04675 0">
        <inertial pos="0.0049 0.0076 0" mass="0.68" diaginertia="0.000399 0.000733 0.000468"/>
        <joint name="RR_hip_joint" type="hinge" axis="1 0 0" range="-0.863 0.863" armature="0.01" damping="0.1" actuatorfrcrange="-23.7 23.7"/>
        <geom name="RR_hip" type="sphere" size="0.045" friction="0.5"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.003 0.0193 -0.0305" mass="1.009" diaginertia="0.0046 0.00469 0.00082"/>
          <joint name="RR_thigh_joint" type="hinge" axis="0 1 0" range="-0.686 4.501" armature="0.01" damping="0.1" actuatorfrcrange="-23.7 23.7"/>
          <geom name="RR_thigh" type="capsule" size="0.02" fromto="0 0 -0.03 0 0 -0.19" friction="0.5"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.0043 0 -0.146" mass="0.196" diaginertia="0.00148 0.0015 0.000036"/>
            <joint name="RR_calf_joint" type="hinge" axis="0 1 0" range="-2.818 -0.888" armature="0.01" damping="0.1" actuatorfrcrange="-35.55 35.55"/>
            <geom name="RR_calf" type="capsule" size="0.013" fromto="0 0 -0.02 0 0 -0.18" friction="0.5"/>
            <geom name="RR_foot" type="sphere" size="0.023" pos="0 0 -0.213" friction="0.8"/>
          </body>
        </body>
      </body>

      <body name="RL_hip" pos="-0.1881 0.04675 0">
        <inertial pos="0.0049 -0.0076 0" mass="0.68" diaginertia="0.000399 0.000733 0.000468"/>
        <joint name="RL_hip_joint" type="hinge" axis="1 0 0" range="-0.863 0.863" armature="0.01" damping="0.1" actuatorfrcrange="-23.7 23.7"/>
        <geom name="RL_hip" type="sphere" size="0.045" friction="0.5"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <inertial pos="-0.003 -0.0193 -0.0305" mass="1.009" diaginertia="0.0046 0.00469 0.00082"/>
          <joint name="RL_thigh_joint" type="hinge" axis="0 1 0" range="-0.686 4.501" armature="0.01" damping="0.1" actuatorfrcrange="-23.7 23.7"/>
          <geom name="RL_thigh" type="capsule" size="0.02" fromto="0 0 -0.03 0 0 -0.19" friction="0.5"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.0043 0 -0.146" mass="0.196" diaginertia="0.00148 0.0015 0.000036"/>
            <joint name="RL_calf_joint" type="hinge" axis="0 1 0" range="-2.818 -0.888" armature="0.01" damping="0.1" actuatorfrcrange="-35.55 35.55"/>
            <geom name="RL_calf" type="capsule" size="0.013" fromto="0 0 -0.02 0 0 -0.18" friction="0.5"/>
            <geom name="RL_foot" type="sphere" size="0.023" pos="0 0 -0.213" friction="0.8"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
