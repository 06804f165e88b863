<mujoco model="arena">
  <!-- Floor, sky, lights and the top-down camera shared by every scene. -->
  <visual>
    <headlight diffuse="0.7 0.7 0.7" ambient="0.5 0.5 0.5" specular="0 0 0"/>
    <global azimuth="120" elevation="-30" offwidth="1920" offheight="1080"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
      height="3072"/>
    <!-- 1 m squares, so distances read off the floor. -->
    <texture name="grid" type="2d" builtin="checker" mark="edge" rgb1="0.30 0.34 0.38"
      rgb2="0.25 0.29 0.33" markrgb="0.45 0.5 0.55" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 12" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="15 15 0.05" material="grid" contype="1" conaffinity="1"/>
    <camera name="top" pos="-2 0.5 15" xyaxes="1 0 0 0 1 0" fovy="45"/>
  </worldbody>
</mujoco>
