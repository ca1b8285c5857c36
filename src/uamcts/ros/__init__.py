"""ROS 1 integration: planner, simulated robot and perception nodes, a robot client.

The paper's system runs on ROS Noetic (Sec. V-B): the robot executes the pours through
MoveIt and an RGB camera measures the level. This subpackage gives the pieces that drop into
such a system, on rospy from Debian's packages (no catkin workspace needed):

- :mod:`uamcts.ros.planner_node`: subscribes to the measured level and the target, publishes
  the next pour ``(alpha, d)``; its parameters are ROS parameters.
- :mod:`uamcts.ros.sim_robot_node`: executes pours on the simulated plant and publishes the
  camera images (rendered by the camera simulator) and the robot state.
- :mod:`uamcts.ros.perception_node`: turns images into levels with the
  :class:`~uamcts.pouring.perception.LevelMeter`.
- :mod:`uamcts.ros.client`: :class:`~uamcts.ros.client.RosRobot`, a
  :class:`~uamcts.pouring.robot.Robot` that drives a robot node over ROS.
- the ``uamcts ros-episode`` command is :mod:`uamcts.cli.ros_episode`; its two modes are
  :mod:`uamcts.ros.node_episode` and :mod:`uamcts.ros.local_episode`.
- ``launch/sim_loop.launch``: the whole closed loop in simulation.

Every topic, type and parameter is in ``docs/ros.md``. ROS is optional: this package and
the nodes' decision logic (:mod:`~uamcts.ros.protocol`, :mod:`~uamcts.ros.settings`,
:mod:`~uamcts.ros.planner_core`, :mod:`~uamcts.ros.robot_core`,
:mod:`~uamcts.ros.perception_core`, :mod:`~uamcts.ros.images`) import without rospy; everything
that needs ROS calls :func:`uamcts.ros.runtime.import_ros`, which raises
:class:`~uamcts.ros.runtime.RosUnavailableError` with the install command when rospy is
missing.
"""

from uamcts.ros.runtime import (
    ENABLE_HINT,
    RosUnavailableError,
    import_ros,
    launch_dir,
    ros_available,
)

__all__ = ["ENABLE_HINT", "RosUnavailableError", "import_ros", "launch_dir", "ros_available"]
