<?xml version="1.0"?>
<!-- A minimal ROS package so that roslaunch finds the launch file and the node executables.
     No catkin workspace: put this folder on ROS_PACKAGE_PATH (the print-env option of
     "uamcts ros-episode" prints the line). -->
<package format="2">
  <name>uamcts_ros</name>
  <version>0.1.0</version>
  <description>Uncertainty-aware MCTS for robotized pouring: planner, simulated robot and
    perception nodes (the Python package uamcts).</description>
  <maintainer email="uamcts@localhost">uamcts developers</maintainer>
  <license>MIT</license>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>actionlib_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
</package>
