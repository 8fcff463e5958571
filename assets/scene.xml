<!--
  Scene of palm-roll-env: the Shadow Hand on its arm mount (shadow_hand.xml), a floor, a table
  whose top is the plane z = 0.40, lights and the two cameras "overview" and "side".
  The object is added by palm_roll_env.scene (MjSpec); it is not part of this file.
-->
<mujoco model="palm_roll_scene">
  <include file="shadow_hand.xml"/>

  <statistic center="0.1 0 0.5" extent="0.8"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.25 0.25 0.25" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="135" elevation="-25" offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.45 0.6 0.78" rgb2="0.05 0.07 0.1"
             width="512" height="3072"/>
    <texture name="grid" type="2d" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texrepeat="8 8" texuniform="true" reflectance="0.2"/>
    <texture name="wood" type="2d" builtin="flat" rgb1="0.62 0.5 0.36" width="64" height="64"/>
    <material name="table" texture="wood" rgba="1 1 1 1" specular="0.1" shininess="0.1"/>
    <material name="table_leg" rgba="0.3 0.3 0.32 1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.6 -0.6 1.8" dir="-0.35 0.35 -1" directional="false" castshadow="true"
           diffuse="0.7 0.7 0.7" specular="0.2 0.2 0.2"/>
    <light name="fill" pos="-0.6 0.8 1.5" dir="0.3 -0.4 -1" castshadow="false" diffuse="0.35 0.35 0.35"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"/>

    <!-- Table: top surface z = 0.40, 0.6 x 0.6 m, centred at x = 0.15 (under the hand's home
         position and extended toward +x, where the fingers point). -->
    <body name="table" pos="0.15 0 0">
      <geom name="table_top" type="box" size="0.3 0.3 0.02" pos="0 0 0.38" material="table"
            friction="1 0.005 0.0001"/>
      <geom name="table_leg_1" type="box" size="0.02 0.02 0.18" pos="0.26 0.26 0.18" material="table_leg"/>
      <geom name="table_leg_2" type="box" size="0.02 0.02 0.18" pos="-0.26 0.26 0.18" material="table_leg"/>
      <geom name="table_leg_3" type="box" size="0.02 0.02 0.18" pos="0.26 -0.26 0.18" material="table_leg"/>
      <geom name="table_leg_4" type="box" size="0.02 0.02 0.18" pos="-0.26 -0.26 0.18" material="table_leg"/>
    </body>

    <!-- 3/4 view of the hand and the table. -->
    <camera name="overview" pos="0.42 -0.36 0.8" xyaxes="0.7270 0.6866 -0.0000 -0.3095 0.3277 0.8927"
            fovy="45"/>
    <!-- Looking along the hand x axis (world +y) at the palm-up home pose, palm height:
         rolling in the hand's y-z plane reads left (wrist) to right (fingertips). -->
    <camera name="side" pos="0.03 -0.40 0.64" xyaxes="1 0 0 0 0 1" fovy="35"/>
  </worldbody>
</mujoco>
