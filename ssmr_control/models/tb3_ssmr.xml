<!--
  TurtleBot3-SSMR: a TurtleBot3 Burger rebuilt as a skid-steering robot with four servo-driven
  wheels, for ssmr_control.sim.mujoco_plant (MuJoCo 4, headless). docs/physics.md describes
  the model and where each number comes from.

  Frames: the free body "base_footprint" has its origin on the ground at the geometric centre of
  the four wheel contacts. That point is the body reference point: a motion-capture marker there
  gives the ground truth. x forward, y left, z up.

  Geometry: wheel radius 0.033 m, wheel separation (track) S = 0.287 m (c = 0.1435 m),
  wheelbase L = 0.110 m (axles at x = +-0.055 m; a TurtleBot3 Burger plate is 0.138 m long and
  the 0.066 m wheels must not touch). Tyre width 0.018 m: each wheel is a capsule across the
  axle, so it touches the ground along a line, two contact points 0.018 m apart.
  Mass: chassis 0.82 kg + 4 wheels x 0.045 kg = 1.0 kg (TurtleBot3 Burger class).

  Tyres: a compliant contact. solimp's impedance rises from 0.1 at first touch to 0.95 at 1 mm
  of deflection, a tyre that stiffens as it is squeezed; with MuJoCo's default (0.9 from first
  touch) a sliding wheel bounces off the floor for a quarter of the time in a turn.

  Ground: one plane per wheel ("ground_*"), each paired with its tyre. On flat ground they all
  lie at z = 0; with terrain the plant moves each one to the tangent plane of the height field
  under its wheel (MuJoCo's own height-field collider would lose the contact frame that the
  anisotropic friction below needs).

  Friction: explicit wheel/ground pairs with anisotropic Coulomb friction,
  friction="lateral longitudinal torsional 0 0". The plane-capsule collider aligns the first
  tangent of the contact frame with the capsule axis, i.e. the wheel axle, so the first
  coefficient is the lateral (scrubbing) one and the second the longitudinal (traction) one.
  Elliptic cones: the friction budget is an ellipse, as for a tyre.

  Drive: a Dynamixel XL430-W250 per wheel in velocity mode (gear ratio 258.5, so the reflected
  rotor inertia, the joint armature, dominates the 45 g wheel). Its PI velocity loop is two
  actuators on the joint: "wheel_*" the proportional part, kv (goal - rate), and
  "wheel_*_integral" the integral part, kp (integral of the goal - angle). The joint clamps
  their sum at the stall torque (actuatorfrcrange: the PWM limit), its damping is the motor's
  back-EMF, its frictionloss the gearbox's friction: together the torque-speed line of the
  datasheet. The plant sets the gains, the back-EMF, the friction and the stall torque at the
  battery voltage; the values below are placeholders. Both wheels of a side get one command.

  ssmr_control.sim.mujoco_plant patches the friction, the centre-of-mass offset along x, the
  drive and the timestep through mujoco.MjSpec.
  Pitfalls (measured): torsional friction much above 1e-3 m stops the robot from turning; the
  stiff wheel loops need integrator="implicitfast"; orientations of geoms are not inherited
  from default classes, so each wheel states its own euler.
-->
<mujoco model="tb3_ssmr">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" solver="Newton"
          jacobian="sparse" impratio="10"/>

  <default>
    <geom contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
    <default class="wheel">
      <geom type="capsule" size="0.033 0.009" mass="0.045" rgba="0.1 0.1 0.1 1"/>
      <joint type="hinge" axis="0 1 0" armature="0.002" damping="0.23" frictionloss="0.05"
             actuatorfrcrange="-1.4 1.4"/>
    </default>
    <default class="servo_p">
      <velocity kv="0.06" ctrlrange="-6.4 6.4"/>
    </default>
    <default class="servo_i">
      <intvelocity kp="6.0" ctrlrange="-6.4 6.4" actrange="-1e9 1e9"/>
    </default>
    <default class="tyre">
      <pair condim="4" friction="1.0 0.4 0.001 0 0" solref="0.01 1"
            solimp="0.1 0.95 0.001 0.5 2"/>
    </default>
    <default class="ground">
      <geom type="plane" size="10 10 0.1" rgba="0.8 0.8 0.8 1"/>
    </default>
  </default>

  <worldbody>
    <geom name="ground_front_left" class="ground"/>
    <geom name="ground_rear_left" class="ground"/>
    <geom name="ground_front_right" class="ground"/>
    <geom name="ground_rear_right" class="ground"/>
    <body name="base_footprint" pos="0 0 0">
      <freejoint name="root"/>
      <!-- the chassis; its x position sets the centre-of-mass offset (patched) -->
      <inertial pos="0 0 0.07" mass="0.82" diaginertia="0.0055 0.0045 0.0060"/>
      <geom name="chassis" type="box" pos="0 0 0.09" size="0.069 0.089 0.05" mass="0"
            rgba="0.3 0.3 0.35 0.5"/>
      <site name="imu" pos="0 0 0.07"/>
      <body name="wheel_front_left" pos="0.055 0.1435 0.033">
        <joint name="wheel_front_left_joint" class="wheel"/>
        <geom name="wheel_front_left" class="wheel" euler="1.5707963267948966 0 0"/>
      </body>
      <body name="wheel_rear_left" pos="-0.055 0.1435 0.033">
        <joint name="wheel_rear_left_joint" class="wheel"/>
        <geom name="wheel_rear_left" class="wheel" euler="1.5707963267948966 0 0"/>
      </body>
      <body name="wheel_front_right" pos="0.055 -0.1435 0.033">
        <joint name="wheel_front_right_joint" class="wheel"/>
        <geom name="wheel_front_right" class="wheel" euler="1.5707963267948966 0 0"/>
      </body>
      <body name="wheel_rear_right" pos="-0.055 -0.1435 0.033">
        <joint name="wheel_rear_right_joint" class="wheel"/>
        <geom name="wheel_rear_right" class="wheel" euler="1.5707963267948966 0 0"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre_front_left" class="tyre" geom1="ground_front_left" geom2="wheel_front_left"/>
    <pair name="tyre_rear_left" class="tyre" geom1="ground_rear_left" geom2="wheel_rear_left"/>
    <pair name="tyre_front_right" class="tyre" geom1="ground_front_right"
          geom2="wheel_front_right"/>
    <pair name="tyre_rear_right" class="tyre" geom1="ground_rear_right" geom2="wheel_rear_right"/>
  </contact>

  <actuator>
    <velocity name="wheel_front_left" joint="wheel_front_left_joint" class="servo_p"/>
    <velocity name="wheel_rear_left" joint="wheel_rear_left_joint" class="servo_p"/>
    <velocity name="wheel_front_right" joint="wheel_front_right_joint" class="servo_p"/>
    <velocity name="wheel_rear_right" joint="wheel_rear_right_joint" class="servo_p"/>
    <intvelocity name="wheel_front_left_integral" joint="wheel_front_left_joint" class="servo_i"/>
    <intvelocity name="wheel_rear_left_integral" joint="wheel_rear_left_joint" class="servo_i"/>
    <intvelocity name="wheel_front_right_integral" joint="wheel_front_right_joint"
                 class="servo_i"/>
    <intvelocity name="wheel_rear_right_integral" joint="wheel_rear_right_joint"
                 class="servo_i"/>
  </actuator>

  <sensor>
    <gyro name="gyro" site="imu"/>
    <framequat name="imu_orientation" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
