<mujoco model="human">
  <!-- A mocap-driven human: torso, head and legs as capsules (visual), one
       cylinder of radius 0.3 m for contacts. Instanced with a prefix by the world. -->
  <default>
    <default class="human">
      <default class="human_visual">
        <geom group="2" contype="0" conaffinity="0" rgba="0.85 0.3 0.25 1"/>
      </default>
      <default class="human_collision">
        <geom group="3" contype="2" conaffinity="2"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="body" mocap="true" pos="3 0 0" childclass="human">
      <geom name="torso_visual" class="human_visual" type="capsule" fromto="0 0 0.95 0 0 1.4" size="0.17"/>
      <geom name="head_visual" class="human_visual" type="sphere" pos="0 0 1.66" size="0.11"
        rgba="0.95 0.8 0.65 1"/>
      <geom name="left_leg_visual" class="human_visual" type="capsule" fromto="0 0.09 0.07 0 0.09 0.88"
        size="0.07" rgba="0.2 0.2 0.4 1"/>
      <geom name="right_leg_visual" class="human_visual" type="capsule" fromto="0 -0.09 0.07 0 -0.09 0.88"
        size="0.07" rgba="0.2 0.2 0.4 1"/>
      <geom name="body_collision" class="human_collision" type="cylinder" pos="0 0 0.9" size="0.3 0.9"/>
      <site name="torso_site" pos="0 0 0.15"/>
    </body>
  </worldbody>
</mujoco>
