"""Other simulators of robofdc's robots, built from a :class:`~robofdc.robots.RobotModel`
and cross-checked against robofdc's own dynamics (``docs/engines.md``).

:mod:`robofdc.engines.mujoco` builds a MuJoCo model (MJCF) of a robot;
:mod:`robofdc.engines.mujoco_loop` runs it in robofdc's closed loop and writes the
log ``robofdc simulate`` writes; :mod:`robofdc.engines.rtb_loop` runs roboticstoolbox's
own PUMA 560 under its own controller and gives such a log's columns. MuJoCo and
roboticstoolbox are imported only when one of their functions runs, so importing
robofdc needs neither (both are in the ``test`` extra).
"""
