<mujoco model="holonomic">
  <!-- An omnidirectional base: planar joints (slides along the world x and y axes and a
       yaw hinge) with velocity servos in the world frame, as a mecanum or omni-wheel base
       behaves once its wheel controller runs. State [x, y, vx, vy, psi], input
       [ax, ay, psi_dot]; the adapter turns the accelerations into velocity targets
       v + a T_s, once per control step. The omni wheels are visual. -->
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.02"/>

  <default>
    <default class="holonomic">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0"/>
        <default class="omni_wheel">
          <geom type="cylinder" size="0.07 0.03" rgba="0.15 0.15 0.15 1"/>
        </default>
      </default>
      <default class="collision">
        <!-- contype 2: touches humans, not the floor (the body has no height DOF). -->
        <geom group="3" contype="2" conaffinity="2"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.15" childclass="holonomic">
      <joint name="slide_x" type="slide" axis="1 0 0" damping="1"/>
      <joint name="slide_y" type="slide" axis="0 1 0" damping="1"/>
      <joint name="yaw" type="hinge" axis="0 0 1" damping="0.5"/>
      <geom name="base_collision" class="collision" type="cylinder" size="0.3 0.1" mass="20"/>
      <geom name="base_visual" class="visual" type="cylinder" size="0.3 0.1" rgba="0.55 0.3 0.8 1"/>
      <geom name="nose_visual" class="visual" type="box" pos="0.22 0 0.11" size="0.08 0.05 0.01"
        rgba="1 0.9 0.2 1"/>
      <geom name="wheel_front_left_visual" class="omni_wheel" pos="0.2 0.2 -0.08" zaxis="1 -1 0"/>
      <geom name="wheel_front_right_visual" class="omni_wheel" pos="0.2 -0.2 -0.08" zaxis="1 1 0"/>
      <geom name="wheel_rear_left_visual" class="omni_wheel" pos="-0.2 0.2 -0.08" zaxis="1 1 0"/>
      <geom name="wheel_rear_right_visual" class="omni_wheel" pos="-0.2 -0.2 -0.08" zaxis="1 -1 0"/>
      <site name="sensor_site" pos="0 0 0"/>
      <camera name="chase" mode="trackcom" pos="-5 0 3" xyaxes="0 -1 0 0.35 0 0.94" fovy="60"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="vx" joint="slide_x" kv="4000"/>
    <velocity name="vy" joint="slide_y" kv="4000"/>
    <velocity name="yaw" joint="yaw" kv="400"/>
  </actuator>

  <custom>
    <numeric name="human_sensor_noise" data="0.01"/>
  </custom>
</mujoco>
