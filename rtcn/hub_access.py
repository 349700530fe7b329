"""Preconditions for talking to the Hugging Face Hub, and Hub failures turned into one-line `RtcnError`s.

Checked before any upload so that a missing token or offline mode fails in a second with the fix,
instead of after LeRobot has loaded the dataset and the HTTP client has retried.
"""

import os

import httpx
from huggingface_hub import get_token
from huggingface_hub.constants import ENV_VARS_TRUE_VALUES
from huggingface_hub.errors import (
    HfHubHTTPError,
    HFValidationError,
    LocalEntryNotFoundError,
    OfflineModeIsEnabled,
    RepositoryNotFoundError,
    RevisionNotFoundError,
)
from huggingface_hub.utils import validate_repo_id

from rtcn.errors import RtcnError

REPO_ID_EXAMPLE = "alice/rtcn_4robots"


def check_repo_id(repo_id: str) -> str:
    """Return `repo_id` if the Hub accepts it as `USER/NAME`, else raise naming the rule it breaks."""
    if repo_id.count("/") != 1 or not all(repo_id.split("/")):
        raise RtcnError(f"repo id {repo_id!r} must be USER/NAME or ORG/NAME, e.g. {REPO_ID_EXAMPLE}")
    try:
        validate_repo_id(repo_id)
    except HFValidationError as err:
        raise RtcnError(f"repo id {repo_id!r} is not valid on the Hub: {str(err).splitlines()[0]}") from err
    return repo_id


def is_offline() -> bool:
    """`HF_HUB_OFFLINE` as huggingface_hub reads it, but at call time (it caches the value at import)."""
    return os.environ.get("HF_HUB_OFFLINE", "").upper() in ENV_VARS_TRUE_VALUES


def require_online(action: str) -> None:
    if is_offline():
        raise RtcnError(f"HF_HUB_OFFLINE is set, so {action} cannot reach the Hub: unset it (`unset HF_HUB_OFFLINE`)")


def require_token() -> None:
    if get_token() is None:
        raise RtcnError("no Hugging Face token found: run `hf auth login` (or set HF_TOKEN) with a write token")


def hub_error(err: Exception, repo_id: str, repo_type: str = "dataset") -> RtcnError | None:
    """The one-line explanation and fix for a Hub failure, or None when `err` is not a Hub failure."""
    if isinstance(err, OfflineModeIsEnabled | LocalEntryNotFoundError):
        return RtcnError(
            f"{repo_id} is not in the local cache and the Hub is not reachable ({type(err).__name__}): "
            "unset HF_HUB_OFFLINE and check the network, or pass --root DIR"
        )
    if isinstance(err, RepositoryNotFoundError):
        return RtcnError(f"{repo_type} {repo_id} was not found on the Hub; if it is private, run `hf auth login` first")
    if isinstance(err, RevisionNotFoundError):
        return RtcnError(f"{repo_type} {repo_id} has no such revision on the Hub: {str(err).splitlines()[0]}")
    if isinstance(err, HfHubHTTPError) and err.response is not None and err.response.status_code in (401, 403):
        return RtcnError(
            f"the Hub refused access to {repo_id} (HTTP {err.response.status_code}): "
            "run `hf auth login` with a token that has write access to that namespace"
        )
    if isinstance(err, HfHubHTTPError | httpx.HTTPError | ConnectionError | TimeoutError):
        return RtcnError(
            f"cannot reach the Hub for {repo_id} ({type(err).__name__}: {str(err).splitlines()[0]}): "
            "check the network (or HF_ENDPOINT) and retry"
        )
    return None
