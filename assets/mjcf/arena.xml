<!--
  The arena: a borderless floor, lights and two cameras. Physics options here are overwritten by
  scene.py from PhysicsParams; the values below are the nominal ones.
-->
<mujoco model="siege_arena">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast" cone="elliptic" impratio="1"/>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="-90" elevation="-60"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.78 0.78 0.76" rgb2="0.70 0.70 0.68"
             width="512" height="512" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 4" dir="0.2 0.3 -1" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1" castshadow="true"/>
    <!-- size 0 0: an infinite plane, drawn as a grid of 0.5 m squares -->
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="0"
          condim="3" friction="1 0.005 0.0001"/>
    <!-- trackcom on a world camera keeps its offset from the centre of mass of the whole model
         (all vehicles at the origin when compiled), so these cameras follow the group's centre -->
    <camera name="top" mode="trackcom" pos="0 0 3.2" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <camera name="oblique" mode="trackcom" pos="0 -1.6 1.9" xyaxes="1 0 0 0 0.6 0.8" fovy="50"/>
  </worldbody>
</mujoco>
