<!-- Drawer with the black handle: it unlatches once the handle is pushed down about 25°
     (the catch's top is 0.01824 m above the bolt's pivot height, 0.31 m). -->
<mujoco model="drawer_black">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="../../robot/panda.xml"/>
  <include file="cabinet.xml"/>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <!-- The catch: the bolt (at x 0.735–0.745 when closed) hooks behind it. -->
    <!-- On a mocap body of its own, moved with the cabinet when the task perturbs it. -->
    <body name="catch_mount" pos="0.85 0 0" mocap="true">
      <geom name="catch" class="latch" type="box" size="0.004 0.015 0.01912" pos="-0.124 0.17 0.30912"/>
    </body>
  </worldbody>
</mujoco>
