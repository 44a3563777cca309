<!-- Fig. 8 of the paper: a rigid surface below the end-effector, approached at 2 cm/s. -->
<mujoco model="contact_surface">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="../robot/panda.xml"/>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <!-- A rigid pedestal whose top (z = 0.47 m) lies 1.6 cm below the fingertips at the
         ready posture. MuJoCo default contact (solref 0.02 1): rigid, no visible penetration. -->
    <geom name="surface" class="world" type="box" size="0.1 0.1 0.235" pos="0.307 0 0.235"
          rgba="0.35 0.4 0.5 1"/>
  </worldbody>
</mujoco>
