"""ROS 1 robots in the fleet: an adapter between a robot's ROS topics and the agent protocol.

Only `python -m agents.ros ...` (or an agent started with the ROS hardware)
imports this package, so nothing else in `agents` needs ROS. The modules split
by what they need: `config`, `convert` and `hardware` are plain Python (tested
without ROS); `bridge` and `sim_robot` import rospy, which Debian's
python3-rospy provides for the system Python. See docs/ros.md.
"""
