"""Control code of the robot tractor: kinematics, path tracking, leader-follower.

Pure Python and numpy, in UTM metres and radians counter-clockwise from east
(the paper's frame). Never imports Django.
"""
