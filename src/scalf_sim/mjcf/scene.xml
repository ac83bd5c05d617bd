<mujoco model="scalf3 flat">
  <include file="scalf3.xml"/>

  <statistic center="0 0 0.6" extent="2.5"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="-130" elevation="-20"/>
  </visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
      height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
      reflectance="0.2"/>
    <material name="terrain" rgba="0.45 0.4 0.35 1"/>
  </asset>

  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" priority="1" friction="0.8 0.005 0.0001" type="plane" size="50 50 0.05" material="groundplane"/>
  </worldbody>

  <keyframe>
    <key name="home" qpos="0 0 0.81 1 0 0 0 0 0.556849058386654 -1.18630230124163 0 0.556849058386654 -1.18630230124163 0 -0.556849058386654 1.18630230124163 0 -0.556849058386654 1.18630230124163" ctrl="0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
