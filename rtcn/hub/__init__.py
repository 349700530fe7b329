"""Publishing rtcn datasets and policies on the Hugging Face Hub, with their cards (templates/ is package data).

Loading by repo id lives with the readers: `rtcn.data.locate.locate_dataset` and
`rtcn.runs.checkpoint.resolve_checkpoint`.
"""

from rtcn.hub.dataset_card import CardConfig, write_dataset_card
from rtcn.hub.policy_push import PolicyPushConfig, push_policy
from rtcn.hub.push import PushConfig, push_dataset

__all__ = [
    "CardConfig",
    "PolicyPushConfig",
    "PushConfig",
    "push_dataset",
    "push_policy",
    "write_dataset_card",
]
