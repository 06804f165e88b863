<mujoco model="diff_drive">
  <!-- A differential-drive base on real contacts: a chassis on a free joint, two
       actuated wheels (velocity servos) and a passive frictionless caster. The
       adapter maps u = [v_dot, theta_dot] to wheel speeds.

       9.7 kg in all. The chassis (8 kg) carries its battery (5 kg) 8 cm behind the
       axle, so it rests on its caster: a chassis balanced on its axle rocks at every
       speed step, and its velocimeter then reads the rocking (the realised v_dot was
       0.27 of g's). Visual geoms carry no mass, the caster's contact is frictionless
       (priority over the floor's condim), and the wheel joints carry a geared hub
       motor's rotor inertia (armature), which the 4 ms step resolves under kv 20. -->
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.004"/>

  <default>
    <default class="diff_drive">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" contype="3" conaffinity="3"/>
        <default class="wheel">
          <geom type="cylinder" size="0.1 0.025" friction="1.5 0.005 0.0001" mass="0.8"/>
        </default>
        <default class="caster">
          <geom type="sphere" size="0.05" condim="1" priority="1" mass="0.1"/>
        </default>
      </default>
      <joint damping="0.01" armature="0.05"/>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.1" childclass="diff_drive">
      <freejoint name="root"/>
      <geom name="chassis_collision" class="collision" type="box" size="0.24 0.16 0.05" mass="3"/>
      <geom name="battery" class="visual" type="box" pos="-0.08 0 -0.01" size="0.05 0.12 0.03"
        mass="5"/>
      <geom name="chassis_visual" class="visual" type="box" size="0.24 0.16 0.05" rgba="0.2 0.7 0.4 1"/>
      <geom name="nose_visual" class="visual" type="box" pos="0.2 0 0.06" size="0.05 0.05 0.01"
        rgba="1 0.9 0.2 1"/>
      <site name="sensor_site" pos="0 0 0.05"/>
      <camera name="chase" mode="trackcom" pos="-5 0 3" xyaxes="0 -1 0 0.35 0 0.94" fovy="60"/>
      <body name="left_wheel" pos="0 0.21 0" zaxis="0 1 0">
        <joint name="left_wheel" type="hinge" axis="0 0 1"/>
        <geom name="left_wheel_collision" class="wheel"/>
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.1 0.025" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="right_wheel" pos="0 -0.21 0" zaxis="0 1 0">
        <joint name="right_wheel" type="hinge" axis="0 0 1"/>
        <geom name="right_wheel_collision" class="wheel"/>
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.1 0.025" rgba="0.1 0.1 0.1 1"/>
      </body>
      <geom name="caster_collision" class="caster" pos="-0.19 0 -0.05"/>
      <geom name="caster_visual" class="visual" type="sphere" size="0.05" pos="-0.19 0 -0.05"
        rgba="0.5 0.5 0.5 1"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_wheel" joint="left_wheel" kv="20" forcerange="-20 20"/>
    <velocity name="right_wheel" joint="right_wheel" kv="20" forcerange="-20 20"/>
  </actuator>


  <custom>
    <numeric name="human_sensor_noise" data="0.01"/>
  </custom>
</mujoco>
