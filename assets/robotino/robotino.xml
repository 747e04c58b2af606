<!-- Festo Robotino (1/2), the robot of Maye & Engel's experiments. Sources for every number are in
     README.md beside this file; x forward, y left, z up; SI units. -->
<mujoco model="robotino">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="robotino">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <!-- hull and bumper touch only the walls (bit 1), wheels only the floor (bit 0) -->
      <default class="collision">
        <geom contype="0" conaffinity="2" group="3" friction="0.5 0.005 0.0001"/>
      </default>
      <default class="wheel">
        <joint type="ball" damping="0.004" armature="0.0001"/>
      </default>
      <default class="wheel_collision">
        <geom type="sphere" size="0.04" mass="0.3" contype="0" conaffinity="1" group="3" friction="1.0 0.005 0.0001" rgba="0.2 0.2 0.2 1"/>
      </default>
      <default class="wheel_visual">
        <geom type="cylinder" size="0.04" contype="0" conaffinity="0" group="2" mass="0" rgba="0.15 0.15 0.15 1"/>
      </default>
      <default class="wheel_axle">
        <site size="0.005" group="4"/>
      </default>
      <default class="ir">
        <site type="box" size="0.006 0.012 0.004" rgba="0.9 0.2 0.1 1" group="4"/>
      </default>
      <!-- velocity servo on each wheel, torque in N m at the wheel (after the 16:1 gear) -->
      <default class="drive">
        <velocity kv="1" forcerange="-0.8 0.8" ctrlrange="-10 10"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="robotino" pos="0 0 0.0" childclass="robotino">
      <freejoint name="root"/>
      <site name="hull" pos="0 0 0" size="0.005" group="4"/>
      <!-- chassis: a 370 mm cylinder, 210 mm high, 11 kg with the wheels -->
      <geom name="hull" class="collision" type="cylinder" size="0.18 0.065" pos="0 0 0.145" mass="9.6" rgba="0.75 0.75 0.78 1"/>
      <geom class="visual" type="cylinder" size="0.18 0.065" pos="0 0 0.145" rgba="0.75 0.75 0.78 1"/>
      <geom class="visual" type="cylinder" size="0.185 0.02" pos="0 0 0.06" rgba="0.1 0.1 0.1 1"/>
      <geom name="top" class="visual" type="cylinder" size="0.17 0.004" pos="0 0 0.212" rgba="0.3 0.3 0.35 1"/>
      <!-- bumper ring around the whole hull, one switch, no direction information -->
      <geom name="bumper" class="collision" type="cylinder" size="0.185 0.02" pos="0 0 0.06" mass="0.5" rgba="0.1 0.1 0.1 1"/>
      <site name="bumper" type="cylinder" size="0.2 0.025" pos="0 0 0.06" rgba="1 0 0 0.1" group="4"/>
      <!-- accelerometer on the main board, body frame -->
      <site name="imu" pos="0 0 0.1" size="0.01" group="4"/>
      <!-- nine Sharp IR rangefinders, IR1 straight ahead, then every 40 deg counter-clockwise; their faces
           sit 1 cm inside the bumper's edge (radius 0.175 m), so a wall in contact reads 1 cm -->
      <site name="IR1" class="ir" pos="0.175000 0.000000 0.06" zaxis="1.000000 0.000000 0"/>
      <site name="IR2" class="ir" pos="0.134058 0.112488 0.06" zaxis="0.766044 0.642788 0"/>
      <site name="IR3" class="ir" pos="0.030388 0.172341 0.06" zaxis="0.173648 0.984808 0"/>
      <site name="IR4" class="ir" pos="-0.087500 0.151554 0.06" zaxis="-0.500000 0.866025 0"/>
      <site name="IR5" class="ir" pos="-0.164446 0.059853 0.06" zaxis="-0.939693 0.342020 0"/>
      <site name="IR6" class="ir" pos="-0.164446 -0.059853 0.06" zaxis="-0.939693 -0.342020 0"/>
      <site name="IR7" class="ir" pos="-0.087500 -0.151554 0.06" zaxis="-0.500000 -0.866025 0"/>
      <site name="IR8" class="ir" pos="0.030388 -0.172341 0.06" zaxis="0.173648 -0.984808 0"/>
      <site name="IR9" class="ir" pos="0.134058 -0.112488 0.06" zaxis="0.766044 -0.642788 0"/>

      <!-- Omniwheel 1 at 60 deg. A ball joint lets the wheel turn about any axis; the motor acts only
           about the hull-fixed axle (site transmission, below), the passive rollers are the free
           rotation about the drive direction. -->
      <body name="wheel1" pos="0.066000 0.114315 0.04">
        <joint name="wheel1" class="wheel"/>
        <geom name="wheel1" class="wheel_collision"/>
        <geom class="wheel_visual" fromto="-0.007500 -0.012990 0 0.007500 0.012990 0"/>
        <site name="wheel1" class="wheel_axle"/>
      </body>
      <!-- Omniwheel 2 at 180 deg. A ball joint lets the wheel turn about any axis; the motor acts only
           about the hull-fixed axle (site transmission, below), the passive rollers are the free
           rotation about the drive direction. -->
      <body name="wheel2" pos="-0.132000 0.000000 0.04">
        <joint name="wheel2" class="wheel"/>
        <geom name="wheel2" class="wheel_collision"/>
        <geom class="wheel_visual" fromto="0.015000 -0.000000 0 -0.015000 0.000000 0"/>
        <site name="wheel2" class="wheel_axle"/>
      </body>
      <!-- Omniwheel 3 at 300 deg. A ball joint lets the wheel turn about any axis; the motor acts only
           about the hull-fixed axle (site transmission, below), the passive rollers are the free
           rotation about the drive direction. -->
      <body name="wheel3" pos="0.066000 -0.114315 0.04">
        <joint name="wheel3" class="wheel"/>
        <geom name="wheel3" class="wheel_collision"/>
        <geom class="wheel_visual" fromto="-0.007500 0.012990 0 0.007500 -0.012990 0"/>
        <site name="wheel3" class="wheel_axle"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- drives the robot along d_1 = (-sin 60, cos 60) for positive speed (API2 project()) -->
    <velocity name="motor1" class="drive" site="wheel1" refsite="hull" gear="0 0 0 -0.500000 -0.866025 0"/>
    <!-- drives the robot along d_2 = (-sin 180, cos 180) for positive speed (API2 project()) -->
    <velocity name="motor2" class="drive" site="wheel2" refsite="hull" gear="0 0 0 1.000000 -0.000000 0"/>
    <!-- drives the robot along d_3 = (-sin 300, cos 300) for positive speed (API2 project()) -->
    <velocity name="motor3" class="drive" site="wheel3" refsite="hull" gear="0 0 0 -0.500000 0.866025 0"/>
  </actuator>

  <sensor>
    <touch name="bumper" site="bumper"/>
    <actuatorfrc name="M1_torque" actuator="motor1"/>
    <actuatorfrc name="M2_torque" actuator="motor2"/>
    <actuatorfrc name="M3_torque" actuator="motor3"/>
    <accelerometer name="accel" site="imu"/>
    <rangefinder name="IR1" site="IR1"/>
    <rangefinder name="IR2" site="IR2"/>
    <rangefinder name="IR3" site="IR3"/>
    <rangefinder name="IR4" site="IR4"/>
    <rangefinder name="IR5" site="IR5"/>
    <rangefinder name="IR6" site="IR6"/>
    <rangefinder name="IR7" site="IR7"/>
    <rangefinder name="IR8" site="IR8"/>
    <rangefinder name="IR9" site="IR9"/>
    <!-- wheel speeds about the axles (rad/s): the speed-dependent no-load current of RobotinoBox-v1;
         sensors do not act on the dynamics, so v0 is unchanged by them -->
    <actuatorvel name="M1_speed" actuator="motor1"/>
    <actuatorvel name="M2_speed" actuator="motor2"/>
    <actuatorvel name="M3_speed" actuator="motor3"/>
  </sensor>
</mujoco>
