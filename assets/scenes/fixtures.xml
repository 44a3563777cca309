<!--
  Simple fixtures for the trackers' tests: a lever on a vertical hinge (the paper's
  coffee-machine experiment on a simple revolute fixture) and a knob on a straight rail
  (a prismatic fixture). The hand grasps each at its bar/knob; the joints are damped, with
  stops.
-->
<mujoco model="fixtures">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="../robot/panda.xml"/>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <!-- Lever: hinge axis vertical at (0.55, 0.08); a radial grip along -y, grasped 8 cm from
         the axis with the fingers closing across it (along x, the direction it turns). The grip
         is a flat-sided block as tall as the finger pads, like a portafilter handle: the grasp
         cannot tilt about it, so the hand must turn with the lever. -->
    <geom class="world" type="cylinder" size="0.02 0.1" pos="0.55 0.08 0.1" rgba="0.4 0.4 0.45 1"/>
    <body name="lever" pos="0.55 0.08 0.25">
      <joint name="lever_hinge" type="hinge" axis="0 0 1" range="-1.6 1.6" damping="0.3" frictionloss="0.05"/>
      <inertial pos="0 -0.05 0" mass="0.2" diaginertia="5e-4 5e-4 5e-4"/>
      <geom class="world" type="box" size="0.006 0.02 0.006" pos="0 -0.02 0" rgba="0.78 0.8 0.82 1"/>
      <geom name="lever_bar" class="world" type="box" size="0.011 0.0325 0.01" pos="0 -0.0775 0"
            rgba="0.78 0.8 0.82 1" friction="1.2 0.01 0.0005" condim="4" solref="0.002 1"/>
    </body>
    <!-- Rail: a knob sliding 15 cm along (cos 200°, sin 200°, 0) from (0.5, -0.2, 0.25). -->
    <body name="slider" pos="0.5 -0.2 0.25" euler="0 0 3.4907">
      <joint name="slider_slide" type="slide" axis="1 0 0" range="0 0.15" damping="20" frictionloss="0.5"/>
      <inertial pos="0 0 0" mass="0.3" diaginertia="1e-3 1e-3 1e-3"/>
      <geom name="slider_knob" class="world" type="capsule" fromto="0 -0.03 0 0 0.03 0" size="0.011"
            rgba="0.78 0.8 0.82 1" friction="1.2 0.01 0.0005" condim="4" solref="0.002 1"/>
    </body>
  </worldbody>
</mujoco>
