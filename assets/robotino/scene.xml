<!-- The Robotino in its rectangular wooden box. The interior size is set by the env
     (RobotinoBoxEnv(arena_size=...)), which moves the walls; the values here are the defaults,
     1.5 m x 0.9 m, walls 0.25 m high and 0.05 m thick. -->
<mujoco model="robotino box">
  <include file="robotino.xml"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <statistic center="0 0 0.1" extent="1.0"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="90" elevation="-60" offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture name="wood" type="2d" builtin="flat" rgb1="0.72 0.58 0.40" width="64" height="64"/>
    <material name="floor" texture="wood" rgba="0.85 0.75 0.6 1"/>
    <material name="wall" rgba="0.65 0.5 0.33 1"/>
  </asset>

  <default>
    <default class="box">
      <geom friction="0.5 0.005 0.0001"/>
      <default class="wall">
        <geom type="box" contype="2" conaffinity="0" material="wall"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 2.5" dir="0 0 -1" directional="true"/>
    <camera name="overview" pos="0 -1.15 1.55" xyaxes="1 0 0 0 0.8 0.6" fovy="50"/>
    <geom name="floor" class="box" type="plane" size="2 2 0.05" contype="1" conaffinity="0" material="floor"/>
    <geom name="wall_px" class="wall" size="0.025 0.5 0.125" pos="0.775 0 0.125"/>
    <geom name="wall_nx" class="wall" size="0.025 0.5 0.125" pos="-0.775 0 0.125"/>
    <geom name="wall_py" class="wall" size="0.8 0.025 0.125" pos="0 0.475 0.125"/>
    <geom name="wall_ny" class="wall" size="0.8 0.025 0.125" pos="0 -0.475 0.125"/>
  </worldbody>
</mujoco>
