<mujoco model="unicycle scene">
  <include file="../arena.xml"/>
  <include file="unicycle.xml"/>
  <include file="../human/human.xml"/>

  <sensor>
    <framepos name="human_rel" objtype="site" objname="torso_site" reftype="site" refname="sensor_site"
      noise="0.01"/>
  </sensor>
</mujoco>
