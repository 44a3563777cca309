<!--
  A cabinet with one drawer: the drawer slides on a prismatic joint (drawer_slide, pulled
  towards the robot = negative) against friction, with a stop at 25 cm; it stays where it is
  left, as a drawer without a soft-close does (so that "opened and let go" can be judged). Its handle is a
  lever on a hinge (handle_hinge, pushed down = negative) with a preloaded return spring. A
  bolt on the lever hooks behind a catch on the cabinet (the catch is in each variant's scene):
  the drawer opens only once the handle is turned far enough for the bolt to clear the catch.

  The cabinet is a mocap body (its pose is set per episode to perturb where the drawer stands);
  the drawer and its handle are its children. Contact groups: the cabinet, drawer and handle
  are "world" geoms (they touch the robot, not
  each other); the bolt and the catch are in group 4 and touch only each other.
-->
<mujoco model="cabinet">
  <default>
    <default class="latch">
      <geom contype="4" conaffinity="4" condim="3" friction="0.3 0.005 0.0001" rgba="0.75 0.6 0.2 1"/>
    </default>
    <!-- Stickers for the wrist camera (their materials are in the scene): touch nothing. -->
    <default class="sticker">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <!-- Cabinet carcass: front face at x = 0.70 m, top at 0.48-0.51 m. The handle is a
         lever 14 cm long, so a hand grasping it from above stays clear of the cabinet. -->
    <body name="cabinet" pos="0.85 0 0" mocap="true">
      <geom class="world" type="box" size="0.15 0.2 0.015" pos="0 0 0.015" rgba="0.55 0.42 0.3 1"/>
      <!-- A mat fixed to the cabinet's base in front of it, with two stickers: what the wrist
           camera sees from above the handle, and moves with the cabinet. -->
      <geom class="sticker" type="box" size="0.12 0.075 0.0005" pos="-0.28 0.075 0.0005" material="sticker_4"/>
      <geom class="sticker" type="box" size="0.12 0.075 0.0005" pos="-0.28 -0.075 0.0005" material="sticker_5"/>
      <geom class="world" type="box" size="0.15 0.2 0.015" pos="0 0 0.495" rgba="0.55 0.42 0.3 1"/>
      <geom class="world" type="box" size="0.15 0.02 0.24" pos="0 0.18 0.24" rgba="0.55 0.42 0.3 1"/>
      <geom class="world" type="box" size="0.15 0.02 0.24" pos="0 -0.18 0.24" rgba="0.55 0.42 0.3 1"/>
      <geom class="world" type="box" size="0.01 0.2 0.24" pos="0.14 0 0.24" rgba="0.5 0.38 0.27 1"/>
      <body name="drawer" pos="-0.15 0 0.25">
        <joint name="drawer_slide" type="slide" axis="1 0 0" range="-0.25 0"
               damping="15" armature="0.5" frictionloss="1"/>
        <inertial pos="0.1 0 0" mass="1.5" diaginertia="0.02 0.02 0.02"/>
        <geom name="drawer_front" class="world" type="box" size="0.01 0.155 0.075" pos="0.0 0 0" rgba="0.8 0.78 0.72 1"/>
        <geom class="world" type="box" size="0.12 0.14 0.005" pos="0.13 0 -0.07" rgba="0.7 0.68 0.62 1"/>
        <body name="handle" pos="-0.015 0 0.06">
          <joint name="handle_hinge" type="hinge" axis="0 1 0" range="-0.7 0" stiffness="3.0"
                 springref="0.4" damping="0.5" armature="0.01"/>
          <inertial pos="-0.08 0 0" mass="0.2" diaginertia="1e-3 1e-3 1e-3"/>
          <geom class="world" type="box" size="0.07 0.006 0.006" pos="-0.07 0.09 0" rgba="0.78 0.8 0.82 1"/>
          <geom class="world" type="box" size="0.07 0.006 0.006" pos="-0.07 -0.09 0" rgba="0.78 0.8 0.82 1"/>
          <geom name="handle_bar" class="world" type="capsule" fromto="-0.14 -0.1 0 -0.14 0.1 0" size="0.011"
                rgba="0.78 0.8 0.82 1" friction="1.2 0.01 0.0005" condim="4" solref="0.002 1"/>
          <geom class="world" type="box" size="0.03 0.004 0.004" pos="0.025 0.17 0" rgba="0.78 0.8 0.82 1"/>
          <geom name="bolt" class="latch" type="box" size="0.005 0.01 0.005" pos="0.055 0.17 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
