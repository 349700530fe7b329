"""The config dataclasses the commands parse their flags into, with their choices and checks.

Light on purpose (no torch, LeRobot, robosuite or MuJoCo): `rtcn --help`, every command's `--help` and
a bad flag value answer at once; the library modules that run a command import their config from here.
"""
