<?xml version="1.0" encoding="UTF-8"?>
<!--
  SROS2 access control policy for ssmr_control (docs/security.md explains its use):
    ros2 security generate_artifacts -k "$ROS_SECURITY_KEYSTORE" -p docs/sros2_policy.xml
  Three enclaves:
    /ssmr/controller  the controller: the only publisher of cmd_vel
    /ssmr/robot       the robot driver (fake_robot here; turtlebot3_node on a TurtleBot3)
    /ssmr/operator    the operator's node: the only one that may send way-points, call the
                      controller's services and set its parameters
  Names are ROS names: relative ones resolve in the profile's namespace, "~x" is the node's
  private name (/controller/x). Namespaced robots (/robot1/...) need the ns attribute changed.
-->
<policy version="0.2.0">
  <contexts>
    <context path="/ssmr/controller">
      <profiles>
        <profile ns="/" node="controller">
          <topics publish="ALLOW">
            <topic>cmd_vel</topic>
            <topic>~status</topic>
            <topic>~mission</topic>
            <topic>~markers</topic>
            <topic>~path</topic>
            <topic>/diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>odom</topic>
            <topic>imu</topic>
            <topic>~waypoints</topic>
            <topic>clock</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~start</service>
            <service>~stop</service>
            <service>~pause</service>
            <service>~resume</service>
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
          </services>
        </profile>
      </profiles>
    </context>
    <context path="/ssmr/robot">
      <profiles>
        <profile ns="/" node="fake_robot">
          <topics subscribe="ALLOW">
            <topic>cmd_vel</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>odom</topic>
            <topic>imu</topic>
            <topic>joint_states</topic>
            <topic>ground_truth/pose</topic>
            <topic>/tf</topic>
            <topic>clock</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~reset</service>
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
          </services>
        </profile>
      </profiles>
    </context>
    <context path="/ssmr/operator">
      <profiles>
        <profile ns="/" node="operator">
          <topics publish="ALLOW">
            <topic>/controller/waypoints</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/controller/status</topic>
            <topic>/controller/mission</topic>
            <topic>/controller/path</topic>
            <topic>/controller/markers</topic>
            <topic>/diagnostics</topic>
            <topic>parameter_events</topic>
          </topics>
          <services request="ALLOW">
            <service>/controller/start</service>
            <service>/controller/stop</service>
            <service>/controller/pause</service>
            <service>/controller/resume</service>
            <service>/controller/describe_parameters</service>
            <service>/controller/get_parameter_types</service>
            <service>/controller/get_parameters</service>
            <service>/controller/list_parameters</service>
            <service>/controller/set_parameters</service>
            <service>/controller/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </context>
  </contexts>
</policy>
