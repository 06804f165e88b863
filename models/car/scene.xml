<mujoco model="car scene">
  <include file="../arena.xml"/>
  <include file="car.xml"/>
  <include file="../human/human.xml"/>

  <sensor>
    <framepos name="human_rel" objtype="site" objname="torso_site" reftype="site" refname="sensor_site"
      noise="0.01"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.08 1 0 0 0  0 0  0 0  0 0"/>
  </keyframe>
</mujoco>
