"""rtcn's LeRobot policies; `--policy.discover_packages_path=rtcn` imports this package, registering them."""

from . import tcn  # noqa: F401  (registers the "tcn" policy type)
