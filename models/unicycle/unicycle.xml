<mujoco model="unicycle">
  <!-- The paper's vehicle (42): state [x, y, v, theta], input [v_dot, theta_dot].
       Planar joints; stiff velocity servos drive the forward speed along the heading
       (site transmission), hold the lateral speed at zero (no side slip), and the
       yaw rate. The adapter turns v_dot into a speed target v + v_dot * T_s. -->
  <compiler angle="radian" autolimits="true"/>
  <!-- 0.1 s: one physics step per control period (the stiff servos are implicit). -->
  <option integrator="implicitfast" timestep="0.1"/>

  <default>
    <default class="unicycle">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0"/>
      </default>
      <default class="collision">
        <!-- contype 2: touches humans, not the floor (the body has no height DOF). -->
        <geom group="3" contype="2" conaffinity="2"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.15" childclass="unicycle">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom name="base_visual" class="visual" type="cylinder" size="0.3 0.12" rgba="0.2 0.4 0.9 1"/>
      <geom name="nose_visual" class="visual" type="box" pos="0.22 0 0.13" size="0.08 0.05 0.01"
        rgba="1 0.9 0.2 1"/>
      <geom name="base_collision" class="collision" type="cylinder" size="0.3 0.12" mass="10"/>
      <site name="sensor_site" pos="0 0 0"/>
      <camera name="chase" mode="trackcom" pos="-5 0 3" xyaxes="0 -1 0 0.35 0 0.94" fovy="60"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="forward" site="sensor_site" gear="1 0 0 0 0 0" kv="20000"/>
    <velocity name="lateral" site="sensor_site" gear="0 1 0 0 0 0" kv="20000"/>
    <velocity name="turn" joint="yaw" kv="2000"/>
  </actuator>


  <custom>
    <!-- Std (m) of the noise on each human's position in the robot frame: the
         `noise` of the framepos sensors the world adds for each human. -->
    <numeric name="human_sensor_noise" data="0.01"/>
  </custom>
</mujoco>
