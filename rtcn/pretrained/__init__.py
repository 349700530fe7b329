"""Policies shipped inside the package, so a fresh install can imitate without training or the Hub.

`DEFAULT_POLICY` is a folder `load_tcn` and `rtcn eval --policy` read: a tcn checkpoint exported by
`recipes/make_default_policy.sh`, whose README.md (the model card) gives the command and its held-out numbers.
"""

import json
from pathlib import Path

from rtcn.data.features import camera_from_key

PRETRAINED_DIR = Path(__file__).parent  # exported policies shipped with the package, one folder each
DEFAULT_POLICY = PRETRAINED_DIR / "tcn_6arms"


def default_policy_cameras() -> list[str]:
    """The cameras the shipped policy reads (its config.json's image features): `rtcn demo` films these, so the
    demo shows the policy what it trained on."""
    features = json.loads((DEFAULT_POLICY / "config.json").read_text())["input_features"]
    return [camera_from_key(key) for key, feature in features.items() if feature["type"] == "VISUAL"]
