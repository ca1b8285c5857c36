<?xml version="1.0"?>
<!--
  The closed pouring loop in simulation: simulated robot + camera, perception, planner.

  Start it with the uamcts command ("uamcts ros-episode" with the launch option starts this
  file, runs one episode and stops it), or with roslaunch in the environment that the
  command's print-env option prints:  roslaunch uamcts_ros sim_loop.launch planner:=mcts

  Every topic, type and parameter: docs/ros.md. The nodes run with the interpreter given by
  the "python" argument (default: $UAMCTS_PYTHON, else python3), which must import uamcts.
-->
<launch>
  <arg name="ns" default="uamcts" doc="namespace of the loop's topics, services and nodes"/>
  <arg name="python" default="$(optenv UAMCTS_PYTHON python3)"
       doc="interpreter that runs the nodes (the one with uamcts installed)"/>
  <arg name="output" default="log" doc="node output: log or screen"/>
  <arg name="respawn" default="false" doc="restart a node that dies"/>
  <arg name="respawn_delay" default="1.0" doc="seconds before a respawn"/>

  <!-- planner -->
  <arg name="with_planner" default="true" doc="start the planner node"/>
  <arg name="planner" default="ua-mcts-1" doc="mcts, ua-mcts-0, mcts-inflated or ua-mcts-1"/>
  <arg name="seconds" default="0.5" doc="planning time per decision, s (0: none)"/>
  <arg name="iterations" default="0" doc="iterations per decision (0: none)"/>
  <arg name="h" default="10.0" doc="sigmoid steepness of Alg. 3"/>
  <arg name="tau" default="0.1" doc="softmax temperature of eq. 4"/>
  <arg name="w" default="2.0" doc="MCTS-inflated factor"/>
  <arg name="model_file" default="" doc="GP model JSON; oracle; empty: fit on simulated pours"/>
  <arg name="c" default="2.5" doc="goal tolerance, % level"/>
  <arg name="max_actions" default="10" doc="pours per episode at most"/>
  <arg name="max_age" default="1.0" doc="oldest measurement planned from, s"/>
  <arg name="command_timeout" default="30.0" doc="wait for the robot's answer, s"/>
  <arg name="planner_seed" default="0" doc="seed of the planner's generator"/>

  <!-- simulated robot and camera -->
  <arg name="seed" default="-1" doc="plant seed at each reset (-1: from the episode number)"/>
  <arg name="time_scale" default="1.0" doc="real seconds per simulated second of a pour"/>
  <arg name="camera_rate" default="5.0" doc="images per second while the robot stands still"/>
  <arg name="camera_seed" default="0" doc="seed of the camera simulator"/>
  <arg name="max_command_age" default="5.0" doc="oldest command the robot executes, s"/>
  <arg name="state_file" default="auto"
       doc="world saved here after each change (auto: ROS_HOME/uamcts_sim_robot.json; empty: none)"/>

  <group ns="$(arg ns)">
    <node pkg="uamcts_ros" type="sim_robot_node" name="sim_robot" launch-prefix="$(arg python)"
          output="$(arg output)" respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)">
      <param name="seed" value="$(arg seed)"/>
      <param name="time_scale" value="$(arg time_scale)"/>
      <param name="camera_rate" value="$(arg camera_rate)"/>
      <param name="camera_seed" value="$(arg camera_seed)"/>
      <param name="max_command_age" value="$(arg max_command_age)"/>
      <param name="state_file" type="str" value="$(arg state_file)"/>
      <param name="camera_fault" type="str" value=""/>
    </node>

    <node pkg="uamcts_ros" type="perception_node" name="perception" launch-prefix="$(arg python)"
          output="$(arg output)" respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)">
      <param name="meter" value="simulated"/>
      <param name="empty_after_reset" value="true"/>
    </node>

    <node if="$(arg with_planner)" pkg="uamcts_ros" type="planner_node" name="planner"
          launch-prefix="$(arg python)"
          output="$(arg output)" respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)">
      <param name="planner" value="$(arg planner)"/>
      <param name="seconds" value="$(arg seconds)"/>
      <param name="iterations" value="$(arg iterations)"/>
      <param name="h" value="$(arg h)"/>
      <param name="tau" value="$(arg tau)"/>
      <param name="w" value="$(arg w)"/>
      <param name="model_file" type="str" value="$(arg model_file)"/>
      <param name="c" value="$(arg c)"/>
      <param name="max_actions" value="$(arg max_actions)"/>
      <param name="max_age" value="$(arg max_age)"/>
      <param name="command_timeout" value="$(arg command_timeout)"/>
      <param name="seed" value="$(arg planner_seed)"/>
    </node>
  </group>
</launch>
