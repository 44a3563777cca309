<!--
  Franka Emika Panda, written for EC Studio from the published kinematics (modified DH, Craig
  convention: a_{i-1}, d_i, alpha_{i-1}; d1 0.333, d3 0.316, a3 0.0825, a4 -0.0825, d5 0.384,
  a6 0.088, flange 0.107), the published joint position/velocity limits and torque limits
  (87 N·m joints 1-4, 12 N·m joints 5-7). Each link body sits at the DH frame of its joint:
  pos = (a_{i-1}, -d_i sin alpha_{i-1}, d_i cos alpha_{i-1}), orientation Rx(alpha_{i-1}),
  joint axis local z. Masses are the usual identified values; inertias are plausible
  diagonal approximations of the link shapes. Collision geometry is capsules and boxes.

  Contact groups: arm geoms contype 2 / conaffinity 1 (they touch the world, never each other);
  world geoms in scenes use contype 1 / conaffinity 2 (class "world"); loose objects use
  class "object" (3 / 3) so they touch both.

  Include this file from a scene (<include file="../robot/panda.xml"/>); the scene sets the
  compiler, options and keyframes. Names used by robot-bridge: joints joint1..joint7,
  custom numeric joint_velocity_limits,
  actuators torque1..torque7, finger_left/finger_right, sites tcp and ft, body link7 (where the
  kinesthetic teaching hand pulls) and hand, sensors ft_force/ft_torque, camera wrist_rgbd.
-->
<mujoco model="panda">
  <default>
    <default class="panda">
      <joint damping="1.0" armature="0.1" frictionloss="0.05" limited="true"/>
      <geom contype="2" conaffinity="1" condim="3" group="2" rgba="0.95 0.95 0.95 1" density="0"/>
      <motor ctrllimited="true"/>
      <default class="wrist">
        <joint damping="0.3" armature="0.05" frictionloss="0.02"/>
      </default>
      <default class="dark">
        <geom rgba="0.18 0.18 0.2 1"/>
      </default>
      <default class="finger">
        <joint type="slide" range="0 0.04" damping="2" armature="0.01" frictionloss="0"/>
        <!-- solmix 0.01: a pad contact takes the solref of what the finger touches, so an
             object decides how stiff it is to grasp (the fingers are light, and MuJoCo scales
             contact stiffness with the mass involved). -->
        <geom type="box" rgba="0.2 0.2 0.22 1" friction="1.2 0.01 0.0005" condim="4" solmix="0.01"/>
      </default>
    </default>
    <default class="world">
      <geom contype="1" conaffinity="2" condim="3" rgba="0.62 0.6 0.56 1"/>
    </default>
    <default class="object">
      <geom contype="3" conaffinity="3" condim="4"/>
    </default>
  </default>

  <worldbody>
    <body name="link0" childclass="panda">
      <inertial pos="-0.041 0 0.05" mass="2.81" diaginertia="0.012 0.015 0.014"/>
      <geom name="link0_geom" type="cylinder" size="0.09 0.07" pos="-0.03 0 0.07" class="dark"/>
      <geom type="capsule" fromto="0 0 0.12 0 0 0.2" size="0.065"/>

      <body name="link1" pos="0 0 0.333">
        <inertial pos="0 -0.04 -0.05" mass="4.97" diaginertia="0.040 0.038 0.012"/>
        <joint name="joint1" axis="0 0 1" range="-2.8973 2.8973"/>
        <geom type="capsule" fromto="0 0 -0.13 0 0 -0.02" size="0.065"/>
        <geom type="sphere" size="0.065"/>

        <body name="link2" quat="0.70710678 -0.70710678 0 0">
          <inertial pos="0 -0.07 0.03" mass="0.646" diaginertia="0.008 0.003 0.008"/>
          <joint name="joint2" axis="0 0 1" range="-1.7628 1.7628"/>
          <geom type="capsule" fromto="0 0 -0.06 0 0 0.06" size="0.06"/>
          <geom type="capsule" fromto="0 0 0 0 -0.17 0" size="0.06"/>

          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0">
            <inertial pos="0.044 0.025 -0.04" mass="3.228" diaginertia="0.037 0.036 0.011"/>
            <joint name="joint3" axis="0 0 1" range="-2.8973 2.8973"/>
            <geom type="capsule" fromto="0 0 -0.15 0 0 -0.02" size="0.06"/>
            <geom type="capsule" fromto="0 0 0 0.0825 0 0" size="0.055"/>

            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0">
              <inertial pos="-0.039 0.095 0.015" mass="3.587" diaginertia="0.026 0.019 0.029"/>
              <joint name="joint4" axis="0 0 1" range="-3.0718 -0.0698"/>
              <geom type="capsule" fromto="0 0 -0.055 0 0 0.055" size="0.057" class="dark"/>
              <geom type="capsule" fromto="0 0 0 -0.0825 0.1 0" size="0.055"/>

              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0">
                <inertial pos="0 0.04 -0.11" mass="1.226" diaginertia="0.035 0.03 0.008"/>
                <joint name="joint5" class="wrist" axis="0 0 1" range="-2.8973 2.8973"/>
                <geom type="capsule" fromto="0 0 -0.27 0 0 -0.05" size="0.05"/>
                <geom type="capsule" fromto="0 0.07 -0.12 0 0.07 -0.03" size="0.035"/>

                <body name="link6" quat="0.70710678 0.70710678 0 0">
                  <inertial pos="0.06 -0.01 0.01" mass="1.666" diaginertia="0.002 0.004 0.005"/>
                  <joint name="joint6" class="wrist" axis="0 0 1" range="-0.0175 3.7525"/>
                  <geom type="capsule" fromto="0 0 -0.05 0 0 0.03" size="0.05" class="dark"/>
                  <geom type="capsule" fromto="0 0 0 0.088 0 0" size="0.045"/>

                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0">
                    <inertial pos="0.01 0.01 0.079" mass="0.735" diaginertia="0.0125 0.01 0.005"/>
                    <joint name="joint7" class="wrist" axis="0 0 1" range="-2.8973 2.8973"/>
                    <geom type="cylinder" fromto="0 0 0.0 0 0 0.1" size="0.045" class="dark"/>
                    <site name="flange" pos="0 0 0.107" size="0.005"/>

                    <!-- F/T sensor between flange and hand; the hand is turned -45° about z. -->
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343">
                      <inertial pos="0 0 0.04" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                      <site name="ft" size="0.008" rgba="1 0.6 0 1"/>
                      <geom name="hand_body" type="box" size="0.025 0.1 0.03" pos="0 0 0.03"/>
                      <geom type="cylinder" size="0.04 0.004" pos="0 0 0.004" class="dark"/>
                      <!-- Wrist RGB-D camera mount: looks along +z (the scenes compile angles in radians). -->
                      <body name="camera_mount" pos="0.055 0 0.02">
                        <geom type="box" size="0.012 0.045 0.013" class="dark"/>
                        <camera name="wrist_rgbd" pos="0.0 0 0.015" euler="3.14159265 0 -1.57079633" fovy="58"/>
                      </body>
                      <site name="tcp" pos="0 0 0.1034" size="0.006" rgba="0 0.8 1 1"/>

                      <body name="finger_left" pos="0 0 0.0584">
                        <inertial pos="0 0.01 0.03" mass="0.015" diaginertia="2e-5 2e-5 5e-6"/>
                        <joint name="finger_left" class="finger" axis="0 1 0"/>
                        <geom name="finger_left_pad" class="finger" size="0.01 0.008 0.023" pos="0 0.008 0.023"/>
                      </body>
                      <body name="finger_right" pos="0 0 0.0584">
                        <inertial pos="0 -0.01 0.03" mass="0.015" diaginertia="2e-5 2e-5 5e-6"/>
                        <joint name="finger_right" class="finger" axis="0 -1 0"/>
                        <geom name="finger_right_pad" class="finger" size="0.01 0.008 0.023" pos="0 -0.008 0.023"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="link7" body2="hand"/>
  </contact>

  <!-- Joint velocity limits (rad/s, joints 1-7): MuJoCo has no such joint attribute, so the
       model carries them as data and the safety supervisor enforces them. -->
  <custom>
    <numeric name="joint_velocity_limits" size="7" data="2.175 2.175 2.175 2.175 2.61 2.61 2.61"/>
  </custom>

  <actuator>
    <motor name="torque1" class="panda" joint="joint1" ctrlrange="-87 87"/>
    <motor name="torque2" class="panda" joint="joint2" ctrlrange="-87 87"/>
    <motor name="torque3" class="panda" joint="joint3" ctrlrange="-87 87"/>
    <motor name="torque4" class="panda" joint="joint4" ctrlrange="-87 87"/>
    <motor name="torque5" class="panda" joint="joint5" ctrlrange="-12 12"/>
    <motor name="torque6" class="panda" joint="joint6" ctrlrange="-12 12"/>
    <motor name="torque7" class="panda" joint="joint7" ctrlrange="-12 12"/>
    <!-- Franka Hand: position-controlled fingers, 0–40 mm each (0–80 mm opening), 70 N. -->
    <position name="finger_left" joint="finger_left" kp="3000" kv="25" ctrlrange="0 0.04" forcerange="-70 70"/>
    <position name="finger_right" joint="finger_right" kp="3000" kv="25" ctrlrange="0 0.04" forcerange="-70 70"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
  </sensor>
</mujoco>
