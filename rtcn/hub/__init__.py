"""Publishing rtcn datasets and policies on the Hugging Face Hub, and loading datasets by repo id."""

from rtcn.hub.dataset_card import CardConfig, write_dataset_card
from rtcn.hub.load import resolve_dataset, resolve_policy
from rtcn.hub.policy_push import PolicyPushConfig, push_policy
from rtcn.hub.push import PushConfig, push_dataset

__all__ = [
    "CardConfig",
    "PolicyPushConfig",
    "PushConfig",
    "push_dataset",
    "push_policy",
    "resolve_dataset",
    "resolve_policy",
    "write_dataset_card",
]
