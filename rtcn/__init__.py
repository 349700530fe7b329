"""rtcn: robot-to-robot imitation from video with Time-Contrastive Networks, inside LeRobot."""

__version__ = "0.1.0"
