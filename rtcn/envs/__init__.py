"""LeRobot env types from rtcn. Importing this registers them (`--env.discover_packages_path=rtcn`)."""

from rtcn.envs.configuration import RtcnImitationEnvConfig

__all__ = ["RtcnImitationEnvConfig"]
