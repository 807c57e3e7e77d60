<!--
  The FR3 + wrist F/T + Franka Hand on a 0.75 m table, with floor and lights.
  World frame = robot base frame (z up); the floor is 0.75 m below the base, so a
  dropped object lands there (the drop detector uses the floor geom).
-->
<mujoco model="handover_scene">
  <include file="fr3.xml"/>

  <statistic center="0.4 0 0.2" extent="1.2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-20"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light name="key_light" pos="0.5 -1 2.5" dir="-0.2 0.4 -1" directional="true"/>
    <light name="fill_light" pos="-1 1 2" dir="0.5 -0.5 -1" directional="true" diffuse="0.3 0.3 0.3"/>
    <!-- Floor: contype 4 (no other geom has it) with conaffinity 1, so it collides only
         with geoms whose contype has bit 1 (objects, gripper; the gripper's pairs with the
         world are excluded in fr3.xml), not with the human's hand (contype 2): with its
         slides at their lowest (z − 0.7 m) the hand stays 0.3 m above the floor (issue
         15: a plane test per hand geom per step saved, results bit-identical). -->
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.75" material="grid" contype="4" conaffinity="1"/>
    <geom name="table" type="box" size="0.3 0.3 0.375" pos="-0.1 0 -0.375" rgba="0.5 0.45 0.4 1"/>
  </worldbody>
</mujoco>
