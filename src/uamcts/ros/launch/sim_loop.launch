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

  <!-- planner: an empty argument leaves its parameter unset, so the node's default applies
       (docs/ros.md) -->
  <arg name="with_planner" default="true" doc="start the planner node"/>
  <arg name="planner" default="" doc="a registered planner name"/>
  <arg name="seconds" default=""
       doc="planning time per decision, s &gt; 0 (unset with iterations set: no time limit)"/>
  <arg name="iterations" default="" doc="iterations per decision, &gt;= 1 (unset: no limit)"/>
  <arg name="h" default="" doc="sigmoid steepness of Alg. 3"/>
  <arg name="tau" default="" doc="softmax temperature of eq. 4"/>
  <arg name="w" default="" doc="MCTS-inflated factor"/>
  <arg name="model_file" default="" doc="GP model JSON; oracle; empty: fit on simulated pours"/>
  <arg name="tolerance" default="" doc="goal tolerance, % level"/>
  <arg name="max_actions" default="" doc="pours per episode at most"/>
  <arg name="actions" default="" doc="grid, or continuous (any action inside the limits)"/>
  <arg name="max_age" default="" doc="oldest measurement planned from, s"/>
  <arg name="command_timeout" default="" doc="wait for the robot's answer, s"/>
  <arg name="planner_seed" default="" doc="seed of the planner's generator"/>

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
      <param name="planner" type="str" value="$(arg planner)"
             unless="$(eval arg('planner') == '')"/>
      <param name="seconds" value="$(arg seconds)" unless="$(eval arg('seconds') == '')"/>
      <param name="iterations" value="$(arg iterations)" unless="$(eval arg('iterations') == '')"/>
      <param name="h" value="$(arg h)" unless="$(eval arg('h') == '')"/>
      <param name="tau" value="$(arg tau)" unless="$(eval arg('tau') == '')"/>
      <param name="w" value="$(arg w)" unless="$(eval arg('w') == '')"/>
      <param name="model_file" type="str" value="$(arg model_file)"
             unless="$(eval arg('model_file') == '')"/>
      <param name="tolerance" value="$(arg tolerance)" unless="$(eval arg('tolerance') == '')"/>
      <param name="max_actions" value="$(arg max_actions)"
             unless="$(eval arg('max_actions') == '')"/>
      <param name="actions" type="str" value="$(arg actions)"
             unless="$(eval arg('actions') == '')"/>
      <param name="max_age" value="$(arg max_age)" unless="$(eval arg('max_age') == '')"/>
      <param name="command_timeout" value="$(arg command_timeout)"
             unless="$(eval arg('command_timeout') == '')"/>
      <param name="seed" value="$(arg planner_seed)" unless="$(eval arg('planner_seed') == '')"/>
    </node>
  </group>
</launch>
