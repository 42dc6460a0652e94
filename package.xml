<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ssmr_control</name>
  <version>0.1.0</version>
  <description>
    Path following for skid-steering mobile robots: the adaptive discontinuous posture law and
    way-point follower of Ibrahim et al., a robust variant that converges from every pose,
    baselines, a kinematic fake robot, rosbag2 recording and offline evaluation.
  </description>
  <maintainer email="ssmr-control@example.org">ssmr_control developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every ROS package the code imports (test/test_package_deps.py checks the list). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- the fake robot's optional /tf broadcast (publish_tf:=true) -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <!-- rosbags and mcap are not in rosdep; pip install rosbags mcap (see README). -->
  <!-- MuJoCo is optional and deliberately not an exec_depend: only the physics plant
       (fake_robot plant:=mujoco, ssmr sim slip/plant/robot) imports mujoco, and it says how
       to install it when it is missing: pip install mujoco==4.0.1 mujoco-core==4.0.1 (README,
       Install). rosdep would only have a pip key for it (python3-mujoco-pip), which Ubuntu
       24.04's externally managed Python refuses, so `rosdep install` stays apt-only. -->

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
