"""The ROS 1 backend of the robot interface, and the simulator served as a ROS Baxter.

Imported only when ``--backend ros`` or ``rapidbaxter sim-server`` is chosen: ROS is
optional (see :mod:`rapidbaxter.robot.ros.env`).
"""
