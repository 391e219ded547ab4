"""rospy wiring: subscribe the robot's topics into RosSensors, publish cmd_vel from RosDrive.

This is the only adapter module that imports rospy (Debian's python3-rospy, for
the system Python). Topic names come from the config and can be remapped on
the command line the ROS way (`/gps/fix:=/ublox/fix`), because the node is
initialised with the process's argv.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Sequence

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, CompressedImage, Imu, NavSatFix

from agents.ros.config import RosConfig
from agents.ros.hardware import CmdVelPublisher, RosHardware

log = logging.getLogger("agents.ros")


class RosBridge:
    """A running ROS node that gives the agent its RosHardware."""

    def __init__(self, config: RosConfig, argv: Sequence[str] | None = None) -> None:
        self.config = config
        # init_node waits for the master as long as it takes: the robot cannot move without it.
        log.info("joining the ROS master at %s", os.environ.get("ROS_MASTER_URI", "(unset)"))
        # disable_signals: the agent handles SIGINT/SIGTERM itself and stops cleanly,
        # publishing zero velocity on the way out.
        rospy.init_node(
            config.node_name,
            argv=list(argv if argv is not None else sys.argv),
            disable_signals=True,
        )
        self.hardware = RosHardware(config, ros_now=rospy.get_time)
        self._subscribers = self._subscribe()
        self._cmd_vel = rospy.Publisher(config.topics.cmd_vel, Twist, queue_size=1)
        self.publisher = CmdVelPublisher(
            self.hardware.ros_drive, self._publish_twist, config.rates.cmd_vel_hz
        ).start()
        log.info("ROS node %s up; topics %s", rospy.get_name(), config.topics)

    def _subscribe(self) -> list[rospy.Subscriber]:
        topics, sensors = self.config.topics, self.hardware.sensors
        subs = [rospy.Subscriber(topics.fix, NavSatFix, sensors.on_fix, queue_size=5)]
        if topics.heading_type == "imu":
            subs.append(rospy.Subscriber(topics.heading, Imu, sensors.on_imu, queue_size=5))
        else:
            subs.append(
                rospy.Subscriber(
                    topics.heading, Odometry, sensors.on_heading_odometry, queue_size=5
                )
            )
        if topics.odometry:
            subs.append(
                rospy.Subscriber(topics.odometry, Odometry, sensors.on_odometry, queue_size=5)
            )
        if topics.battery:
            subs.append(rospy.Subscriber(topics.battery, BatteryState, sensors.on_battery))
        if topics.camera:
            subs.append(rospy.Subscriber(topics.camera, CompressedImage, sensors.on_camera))
        return subs

    def _publish_twist(self, u_mps: float, r_rps: float) -> None:
        twist = Twist()
        twist.linear.x, twist.angular.z = u_mps, r_rps
        self._cmd_vel.publish(twist)

    def close(self) -> None:
        self.publisher.stop()  # leaves a zero command on the topic
        for sub in self._subscribers:
            sub.unregister()
        rospy.signal_shutdown("adapter stopped")
