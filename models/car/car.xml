<mujoco model="car">
  <!-- A car-like robot on wheel contacts: a chassis on a free joint, two driven rear
       wheels (velocity servos) and two steered front wheels (position servos on the
       steering hinges, free to roll). The root body's origin is the rear axle centre,
       the reference point of the kinematic bicycle model x = [x, y, v, theta, delta],
       u = [v_dot, delta_dot]. The adapter steers the front wheels to Ackermann angles and
       drives the rear ones as an electronic differential, about the bicycle's one centre.
       The drive joints' armature is the motors' reflected rotor inertia: without it the
       kv 20 servo on a 2e-3 kg m^2 wheel is far stiffer than the 4 ms step resolves, and
       a speed step surged the chassis to 1.17-1.44 of it within a period. -->
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.004"/>

  <default>
    <default class="car">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0"/>
        <default class="wheel_visual">
          <geom type="cylinder" size="0.08 0.025" rgba="0.1 0.1 0.1 1"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" contype="3" conaffinity="3"/>
        <default class="wheel">
          <geom type="cylinder" size="0.08 0.025" friction="1.5 0.005 0.0001" mass="0.6"/>
        </default>
      </default>
      <joint damping="0.01"/>
      <default class="steer">
        <joint type="hinge" axis="0 0 1" range="-0.7 0.7" damping="0.5" armature="0.01"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.08" childclass="car">
      <freejoint name="root"/>
      <geom name="chassis_collision" class="collision" type="box" pos="0.2 0 0.07" size="0.32 0.17 0.04"
        mass="8"/>
      <geom name="chassis_visual" class="visual" type="box" pos="0.2 0 0.07" size="0.32 0.17 0.04"
        rgba="0.9 0.45 0.15 1"/>
      <geom name="nose_visual" class="visual" type="box" pos="0.46 0 0.115" size="0.05 0.08 0.01"
        rgba="1 0.9 0.2 1"/>
      <site name="sensor_site" pos="0 0 0"/>
      <camera name="chase" mode="trackcom" pos="-5 0 3" xyaxes="0 -1 0 0.35 0 0.94" fovy="60"/>
      <body name="rear_left_wheel" pos="0 0.2 0" zaxis="0 1 0">
        <joint name="rear_left_wheel" type="hinge" axis="0 0 1" armature="0.05"/>
        <geom name="rear_left_wheel_collision" class="wheel"/>
        <geom name="rear_left_wheel_visual" class="wheel_visual"/>
      </body>
      <body name="rear_right_wheel" pos="0 -0.2 0" zaxis="0 1 0">
        <joint name="rear_right_wheel" type="hinge" axis="0 0 1" armature="0.05"/>
        <geom name="rear_right_wheel_collision" class="wheel"/>
        <geom name="rear_right_wheel_visual" class="wheel_visual"/>
      </body>
      <body name="front_left_knuckle" pos="0.4 0.2 0">
        <joint name="front_left_steer" class="steer"/>
        <geom name="front_left_knuckle_visual" class="visual" type="sphere" size="0.02" mass="0.1"/>
        <body name="front_left_wheel" zaxis="0 1 0">
          <joint name="front_left_wheel" type="hinge" axis="0 0 1"/>
          <geom name="front_left_wheel_collision" class="wheel"/>
          <geom name="front_left_wheel_visual" class="wheel_visual"/>
        </body>
      </body>
      <body name="front_right_knuckle" pos="0.4 -0.2 0">
        <joint name="front_right_steer" class="steer"/>
        <geom name="front_right_knuckle_visual" class="visual" type="sphere" size="0.02" mass="0.1"/>
        <body name="front_right_wheel" zaxis="0 1 0">
          <joint name="front_right_wheel" type="hinge" axis="0 0 1"/>
          <geom name="front_right_wheel_collision" class="wheel"/>
          <geom name="front_right_wheel_visual" class="wheel_visual"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- The steered wheels sweep close to the chassis: they touch only the floor and humans. -->
    <exclude name="base_front_left_wheel" body1="base" body2="front_left_wheel"/>
    <exclude name="base_front_right_wheel" body1="base" body2="front_right_wheel"/>
  </contact>

  <actuator>
    <velocity name="drive_left" joint="rear_left_wheel" kv="20" forcerange="-20 20"/>
    <velocity name="drive_right" joint="rear_right_wheel" kv="20" forcerange="-20 20"/>
    <position name="steer_left" joint="front_left_steer" kp="400" kv="4" ctrlrange="-0.7 0.7"/>
    <position name="steer_right" joint="front_right_steer" kp="400" kv="4" ctrlrange="-0.7 0.7"/>
  </actuator>

  <custom>
    <numeric name="human_sensor_noise" data="0.01"/>
  </custom>
</mujoco>
