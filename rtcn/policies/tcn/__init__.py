"""The `tcn` LeRobot policy: importing this package registers it with `PreTrainedConfig`."""

from .configuration_tcn import TCNConfig
from .modeling_tcn import TCNPolicy
from .processor_tcn import make_tcn_pre_post_processors

__all__ = ["TCNConfig", "TCNPolicy", "make_tcn_pre_post_processors"]
