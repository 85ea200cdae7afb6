<!--
  One two-wheel differential-drive UGV: structure, classes, contact and actuator settings only.
  Its geometry and wheel masses come from VehicleSpec, in siege_mj/config.py, written in at build
  time by siege_mj/sim/scene.py (vehicle_mjspec); the defaults are Table 3 of the paper: chassis
  119.75 x 105.01 x 79.07 mm, wheel diameter 60.5 mm, 84.67 mm between the two wheel contact centres
  (the paper's "wheelbase", read as the track). Units: SI (m, kg, s, rad).

  The body origin is the ground point midway between the wheel contact points, so a pose
  (x, y, yaw) places the vehicle on the floor at z = 0.

  Stated assumptions (no source in the paper):
  - Mass 0.5 kg in all (chassis 0.44 kg incl. battery and electronics, 30 g per wheel): typical of
    robot kits of this size built on N20 gear motors and a 2S battery. The total is
    PhysicsParams.vehicle_mass_kg (calibrated and randomized), each wheel VehicleSpec.wheel_mass_kg;
    scene.py gives the chassis the rest.
  - Chassis inertia: a uniform box of the chassis dimensions (MuJoCo computes it from the geom).
  - Motors: N20 micro metal gear motor, 6 V, 1:100, ~300 rpm no-load (31.4 rad/s) and ~0.1 N*m
    (about 1 kg*cm) stall torque; modelled as a wheel-velocity servo whose torque is clamped to the
    stall torque (forcerange). 300 rpm on a 60.5 mm wheel is 0.95 m/s, above the 0.5 m/s envelope.
  - Wheel armature 5e-4 kg*m^2: the motor's rotor inertia reflected through the 1:100 gearbox
    (about 0.5 g*cm^2 x 100^2). It dominates the wheel's own inertia, and it also keeps the torque-
    clamped velocity servo well conditioned at a 5 ms step (with no armature the clamped servo
    rings and a wheel briefly turns backwards when it slips).
  - Friction: rubber tyre on a hard floor. Sliding 1.0; torsional 1 mm; rolling 0.3 mm (a rolling
    resistance coefficient of 0.01 times the wheel radius).
  - Passive support: two frictionless (condim 1) ball casters, front and rear, so the chassis cannot
    pitch and the casters add no drag.
  Wheel contact is a sphere of the wheel radius: a cylinder standing on a plane gets two edge contacts
  and crabs (docs/design.md section 3). The cylinder is visual only.
-->
<mujoco model="ugv">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="ugv">
      <default class="chassis">
        <geom type="box" contype="2" conaffinity="3" condim="3" friction="0.5 0.005 0.0001"
              rgba="0.8 0.8 0.8 1"/>
      </default>
      <default class="wheel_contact">
        <!-- priority 1: the wheel's friction, not the floor's, sets the wheel-ground contact -->
        <geom type="sphere" contype="0" conaffinity="1" condim="6" priority="1"
              friction="1.0 0.001 0.0003" group="3"/>
      </default>
      <default class="wheel_visual">
        <geom type="cylinder" contype="0" conaffinity="0" mass="0" group="1"
              rgba="0.12 0.12 0.12 1"/>
      </default>
      <default class="caster">
        <geom type="sphere" mass="0" contype="0" conaffinity="1" condim="1"
              priority="1" group="3" rgba="0.5 0.5 0.5 1"/>
      </default>
      <default class="wheel_joint">
        <joint type="hinge" axis="0 1 0" damping="0" armature="0.0005"/>
      </default>
      <default class="wheel_motor">
        <!-- kv: N*m*s/rad; ctrlrange: wheel speed in rad/s (motor no-load speed); forcerange: stall torque -->
        <velocity kv="0.1" ctrlrange="-31.4 31.4" forcerange="-0.1 0.1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="ugv">
      <freejoint name="root"/>
      <!-- sizes and positions: scene.py, from VehicleSpec -->
      <geom name="chassis" class="chassis"/>
      <geom name="front_caster" class="caster"/>
      <geom name="rear_caster" class="caster"/>
      <!-- a white tab on the chassis' front half (size fixed: a marker, not part of the robot) -->
      <geom name="heading_marker" type="box" size="0.02 0.01 0.002" contype="0" conaffinity="0"
            mass="0" group="1" rgba="1 1 1 1"/>
      <site name="origin" pos="0 0 0" size="0.005"/>
      <body name="left_wheel">
        <joint name="left_wheel" class="wheel_joint"/>
        <geom name="left_wheel_contact" class="wheel_contact"/>
        <geom name="left_wheel_visual" class="wheel_visual" euler="1.5707963 0 0"/>
      </body>
      <body name="right_wheel">
        <joint name="right_wheel" class="wheel_joint"/>
        <geom name="right_wheel_contact" class="wheel_contact"/>
        <geom name="right_wheel_visual" class="wheel_visual" euler="1.5707963 0 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_motor" class="wheel_motor" joint="left_wheel"/>
    <velocity name="right_motor" class="wheel_motor" joint="right_wheel"/>
  </actuator>

  <sensor>
    <framepos name="position" objtype="site" objname="origin"/>
    <framequat name="orientation" objtype="site" objname="origin"/>
    <velocimeter name="body_linear_velocity" site="origin"/>
    <gyro name="body_angular_velocity" site="origin"/>
    <jointvel name="left_wheel_speed" joint="left_wheel"/>
    <jointvel name="right_wheel_speed" joint="right_wheel"/>
  </sensor>
</mujoco>
