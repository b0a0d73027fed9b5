"""The operator station and the robot station: two computers joined by ZeroMQ.

:mod:`~typetele.station.transport` is the wire protocol (one frame per message: a
msgpack header and raw numpy buffers, never pickle), :mod:`~typetele.station.auth`
the token check, :mod:`~typetele.station.robot_station` the side beside the robot
(drivers, twist guards, watchdogs, the state and camera streams) and
:mod:`~typetele.station.remote_robot` the operator's side: a
:class:`~typetele.teleop.rig.Rig` whose drivers speak to the station. ``pyzmq`` and
``msgpack`` are imported inside these modules, so importing this package is cheap.
"""
