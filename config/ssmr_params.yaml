# Every parameter of the ssmr_control nodes, in the ros__parameters convention.
#   ros2 run ssmr_control controller --ros-args --params-file config/ssmr_params.yaml
#   ssmr node fake_robot --ros-args --params-file config/ssmr_params.yaml
# Defaults are the paper's Table 1 and the TurtleBot3 bridge's. Doubles must be written
# with a decimal point (2.0, not 2): rclpy refuses an integer for a double parameter.
# test/test_install.py checks that this file lists exactly the declared parameters.
controller:
  ros__parameters:
    # posture law: paper, robust, astolfi, graceful, pure_pursuit
    law: "robust"
    # ICR offset from the COG along the body x axis, eq. 2 [m]; non-zero [-1, 1]
    x_icr: 0.045
    # distance gain of eq. 14, law 'paper' [1/s] [0, 100]
    k1: 1.2
    # angle gain of eq. 15, law 'paper' [1/s] [0, 100]
    k2: 1.5
    # distance gain of the polar laws (robust, astolfi, pure_pursuit) [1/s] [0, 100]
    k_rho: 1.2
    # bearing gain of the polar laws [1/s] [0, 100]
    k_alpha: 3.0
    # approach-angle weight of the polar laws [-] [0, 100]
    k_beta: 2.0
    # half the track width, eq. 20 [m] [0, 2]
    c: 0.1435
    # wheel speed limit of Algorithm 2 [m/s] [0, 10]
    v_max: 0.2
    # lift commands past this speed dead band [m/s]; 0 = off, 0.01 for the TurtleBot3 bridge [0, 1]
    deadband_v: 0.0
    # lift commands past this yaw-rate dead band [rad/s]; 0 = off, 0.01 for the TurtleBot3 bridge [0, 1]
    deadband_w: 0.0
    # epsilon of Algorithm 1 [-]; 0 = the mission's value [0, 10]
    tolerance: 0.0
    # Sigma at which the last way-point is reached [-]; 0 = the mission's [0, 10]
    goal_tolerance: 0.0
    # control loop rate [Hz] (TurtleBot3 odometry is 20 Hz) [1, 1000]
    control_rate: 20.0
    # odometry older than this (receipt time) is stale: command zero [s] [0.01, 60]
    odom_timeout: 0.5
    # a running mission fails after this long [s]; 0 = never [0, 1e+06]
    mission_timeout: 0.0
    # YAML mission to load (validated; a bad file is rejected)
    mission_file: ""
    # start the mission as soon as it is loaded and odometry arrives
    autostart: true
    # heading from the IMU orientation, position from odometry (as in the paper)
    use_imu_yaw: true
    # publish cmd_vel as TwistStamped (else Twist); match turtlebot3_node's enable_stamped_cmd_vel (read-only at run time)
    use_stamped_cmd_vel: true
    # fixed frame of odometry, way-points and the published path
    odom_frame: "odom"
    # robot frame, stamped on cmd_vel
    base_frame: "base_footprint"
fake_robot:
  ros__parameters:
    # the plant's ICR offset, eq. 2 [m] (may differ from the controller's) [-1, 1]
    x_icr: 0.045
    # half the track width, eq. 20 [m] [0.001, 2]
    c: 0.1435
    # each track saturates at this speed [m/s] (TurtleBot3: 0.22) [0.001, 10]
    wheel_speed_limit: 0.22
    # odom, imu and joint_states rate [Hz] [1, 1000]
    publish_rate: 20.0
    # internal RK4 step of eq. 2 [s] [1e-05, 0.1]
    integration_dt: 0.001
    # a command older than this stops the robot [s]; 0 = never [0, 60]
    cmd_timeout: 1.0
    # start pose [x m, y m, theta rad]; ~/reset returns here
    initial_pose: [0.0, 0.0, 0.0]
    # emulate the OpenCR bridge: int32(v*100)/100, int32(w*100)/100
    quantize: false
    # subscribe cmd_vel as TwistStamped (else Twist) (read-only at run time)
    use_stamped_cmd_vel: true
    # also broadcast odom -> base_footprint on /tf (needs tf2_msgs) (read-only at run time)
    publish_tf: false
    # odometry frame (read-only at run time)
    odom_frame: "odom"
    # robot frame (COG) (read-only at run time)
    base_frame: "base_footprint"
    # IMU frame (read-only at run time)
    imu_frame: "imu_link"
