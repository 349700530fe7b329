"""LeRobot auto-discovery shim: importing it registers rtcn's `tcn` policy (the code lives in rtcn)."""

from rtcn.policies.tcn import TCNConfig, TCNPolicy, make_tcn_pre_post_processors

__all__ = ["TCNConfig", "TCNPolicy", "make_tcn_pre_post_processors"]
